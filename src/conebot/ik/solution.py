"""The result of one IK solve, FK-verified: shared by the closed form and the numerical solvers.

**Failure convention.** The closed form *proves* reachability, so :func:`~conebot.ik.ik`
raises :class:`~conebot.errors.UnreachableError` with the distance outside the workspace.
Numerical solvers cannot prove anything: they always return a result, with
``converged=False`` and the FK-verified residual when they did not meet their tolerance. No
solver ever reports ``converged=True`` unless the FK-verified errors are within tolerance.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from conebot._validate import FloatArray
from conebot.model.arm import Arm
from conebot.model.planar import cos_sin_scalar, pitch, tail_sums, wrap_angle


class IkSolution(NamedTuple):
    """One IK solution, verified by forward kinematics.

    Attributes:
        q: Joint angles [rad], shape (4,), wrapped to (−π, π].
        branch: Closed-form branch name, or the numerical method's name.
        within_limits: Whether q lies within the arm's position limits.
        position_error_m: ‖fk(q) − p‖ [m].
        pitch_error_rad: |pitch of link 4| [rad] (0 means level).
        converged: Whether the errors are within the solver's tolerance.
        iterations: Solver iterations (0 for the closed form).
        time_s: Wall time of the solve [s].
        note: Anything the user should know (e.g. q1 taken from q_ref on the base axis).
    """

    q: FloatArray
    branch: str
    within_limits: bool
    position_error_m: float
    pitch_error_rad: float
    converged: bool = True
    iterations: int = 0
    time_s: float = 0.0
    note: str = ""


def tcp_and_pitch(arm: Arm, q1: float, q2: float, q3: float, q4: float) -> tuple[float, ...]:
    """TCP position (x, y, z) [m] and the unwrapped link-4 pitch [rad] from plain floats."""
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin_scalar(arm, q1, q2, q3, q4)
    rho, _, _, hs, _, _ = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    return c1 * rho, s1 * rho, arm.d1 + hs, pitch(arm, q2, q3, q4)


def within_limits(arm: Arm, q: list[float] | tuple[float, ...]) -> bool:
    """Whether the configuration lies within the arm's position limits."""
    lim = arm.limits
    return all(
        lo <= v <= hi for v, lo, hi in zip(q, lim.position_min, lim.position_max, strict=True)
    )


def verified(
    arm: Arm,
    q: list[float],
    p: tuple[float, float, float],
    branch: str,
    tol: float,
    iterations: int = 0,
    time_s: float = 0.0,
    note: str = "",
) -> IkSolution:
    """Package q (plain floats) as an :class:`IkSolution` with its FK-verified errors.

    ``converged`` is true only when both errors are within ``tol`` ([m] and [rad]); a note
    states the residual otherwise (unless a note is given).
    """
    fx, fy, fz, raw_pitch = tcp_and_pitch(arm, *q)
    x, y, z = p
    perr = math.sqrt((fx - x) ** 2 + (fy - y) ** 2 + (fz - z) ** 2)
    perr_pitch = abs(wrap_angle(raw_pitch))
    qa = np.array(q)
    qa.flags.writeable = False
    conv = perr <= tol and perr_pitch <= tol
    if not conv and not note:
        note = f"did not converge: residual {perr:.3g} m, pitch {perr_pitch:.3g} rad"
    return IkSolution(
        qa, branch, within_limits(arm, q), perr, perr_pitch, conv, iterations, time_s, note
    )
