"""Closed-loop IK (CLIK) for tracking a Cartesian path with the cone level.

The level-cone task has a square 3×3 Jacobian (:func:`conebot.model.kinematics.task_jacobian`), so
the CLIK law is ``q̇ = J_task(q)⁻¹ (ṗ_d(t) + K·(p_d(t) − p(q)))`` on q = (q1, q2, q3), with
q4 = γ − q2 − q3 throughout. Three integrators:

* ``explicit-euler``: ``q⁺ = q + dt·f(t, q)``;
* ``implicit-euler``: ``q⁺ = q + dt·f(t + dt, q⁺)`` (solved by Newton with scipy);
* ``trapezoidal``: ``q⁺ = q + dt/2·(f(t, q) + f(t + dt, q⁺))``.

Linearised, ``e⁺ = ρ·e`` with ρ = 1 − K·dt, 1/(1 + K·dt) and (1 − K·dt/2)/(1 + K·dt/2): explicit
Euler is stable only for K·dt < 2, the others for every K·dt > 0 (the trapezoidal rule
oscillating beyond 2). :func:`largest_stable_gain_dt` measures it on the real arm (docs/ik.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import root

from conebot._validate import FloatArray, check_array
from conebot.errors import InputError
from conebot.model.arm import Arm
from conebot.model.kinematics import level_configuration, task_jacobian, tcp_position

Scheme = Literal["explicit-euler", "implicit-euler", "trapezoidal"]
SCHEMES: tuple[Scheme, ...] = ("explicit-euler", "implicit-euler", "trapezoidal")
"""The integration schemes :func:`track_line` accepts."""
DIVERGED_M = 1.0
"""A run whose task error exceeds this [m] is declared unstable."""


@dataclass(frozen=True, slots=True)
class Tracking:
    """A CLIK run along a straight line.

    Attributes:
        t: Sample times (T,) [s].
        q: Configurations (T, 4) [rad], level throughout.
        p_desired: Desired TCP positions (T, 3) [m].
        error_m: Task-space error ‖p_d − p(q)‖ at each sample (T,) [m].
        stable: Whether the error stayed bounded (below DIVERGED_M and shrinking).
    """

    t: FloatArray
    q: FloatArray
    p_desired: FloatArray
    error_m: FloatArray
    stable: bool

    @property
    def max_error_after_transient_m(self) -> float:
        """Largest error over the second half of the run [m]."""
        return float(np.max(self.error_m[len(self.error_m) // 2 :]))


def track_line(
    arm: Arm,
    p0: ArrayLike,
    p1: ArrayLike,
    q_start: ArrayLike,
    *,
    duration: float,
    gain: float,
    dt: float,
    scheme: Scheme,
) -> Tracking:
    """Track the constant-velocity line p0 → p1 with CLIK.

    Args:
        arm: The arm.
        p0: Line start (3,) [m].
        p1: Line end (3,) [m].
        q_start: Initial independent joints (q1, q2, q3) [rad]; an initial error is allowed.
        duration: Time to travel the line [s].
        gain: Feedback gain K [1/s].
        dt: Integration step [s].
        scheme: One of :data:`SCHEMES`.
    """
    a, b = check_array(p0, 3, "p0"), check_array(p1, 3, "p1")
    qt = check_array(q_start, 3, "q_start").copy()
    if scheme not in SCHEMES:
        raise InputError(f"scheme must be one of {', '.join(SCHEMES)}, got {scheme!r}")
    for name, value in (("duration", duration), ("gain", gain), ("dt", dt)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name} must be finite and > 0, got {value}")
    v = (b - a) / duration
    n = round(duration / dt)

    def p_d(t: float) -> FloatArray:
        return a + v * min(max(t, 0.0), duration)

    def f(t: float, q: FloatArray) -> FloatArray:
        e = p_d(t) - tcp_position(arm, level_configuration(arm, q))
        rhs = (v if t <= duration * (1 + 1e-12) else 0.0 * v) + gain * e
        step: FloatArray = np.asarray(np.linalg.solve(task_jacobian(arm, q), rhs), np.float64)
        return step

    ts: FloatArray = np.arange(n + 1, dtype=np.float64) * dt
    Q = np.empty((n + 1, 3))
    Q[0] = qt
    stable = True
    for k in range(n):
        t, q = ts[k], Q[k]
        fk_ = f(t, q)
        if scheme == "explicit-euler":
            q_next = q + dt * fk_
        else:
            # implicit Euler: x = q + dt·f(t+dt, x)
            # trapezoidal:    x = q + dt/2·(f(t, q) + f(t+dt, x))
            w_now = 0.0 if scheme == "implicit-euler" else 0.5
            w_next = 1.0 - w_now
            sol = root(
                lambda x, t=t, q=q, f_now=fk_, w_now=w_now, w_next=w_next: (
                    x - q - dt * (w_now * f_now + w_next * f(t + dt, x))
                ),
                q + dt * fk_,
                method="hybr",
                tol=1e-13,
            )
            q_next = np.asarray(sol.x, dtype=np.float64)
        Q[k + 1] = q_next
        err = float(
            np.linalg.norm(p_d(ts[k + 1]) - tcp_position(arm, level_configuration(arm, q_next)))
        )
        if not np.isfinite(err) or err > DIVERGED_M:
            stable = False
            Q = Q[: k + 2]
            ts = ts[: k + 2]
            break
    qfull = level_configuration(arm, Q)
    P = np.array([p_d(t) for t in ts])
    error = np.linalg.norm(P - tcp_position(arm, qfull), axis=1)
    if stable and len(error) > 4:
        stable = bool(error[-1] <= max(float(error[0]), 1e-9))
    return Tracking(ts, qfull, P, error, stable)


def largest_stable_gain_dt(
    arm: Arm,
    p0: ArrayLike,
    p1: ArrayLike,
    q_start: ArrayLike,
    *,
    scheme: Scheme,
    dt: float = 0.01,
    duration: float = 1.0,
    grid: ArrayLike = (0.5, 1.0, 1.5, 1.8, 1.9, 1.95, 2.05, 2.1, 2.5, 3.0, 5.0, 10.0, 20.0, 50.0),
) -> float:
    """Largest K·dt on ``grid`` for which the run stays stable (0.0 if none is).

    The run starts with the error of q_start and must bring it down, not just bound it.
    """
    best = 0.0
    for kdt in np.asarray(grid, dtype=float):
        run = track_line(
            arm, p0, p1, q_start, duration=duration, gain=kdt / dt, dt=dt, scheme=scheme
        )
        if run.stable:
            best = max(best, float(kdt))
    return best
