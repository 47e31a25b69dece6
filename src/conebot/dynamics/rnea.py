"""Recursive Newton–Euler inverse dynamics of the conebot arm, batched over leading axes.

Joint 1 turns about the base's vertical axis and joints 2–4 about parallel horizontal axes, so
in frame 1's axes every frame origin lies in one plane and every link frame is a rotation about
one axis: the recursion is planar, all links at once, with gravity without a second pass; the
payload (a solid sphere) rides on link 4 as a fourth body. Batches run in chunks of
:data:`~conebot.dynamics.rnea_numpy.CHUNK` samples (:mod:`conebot.dynamics.rnea_numpy`); the
numbers are the generic base-frame recursion's to round-off (tested against a frozen copy of
it, and against pinocchio and MuJoCo). :func:`inverse_dynamics` runs the same recursion as a
compiled scalar loop (:mod:`conebot.dynamics.rnea_kernel`, its dispatch rule and why);
:func:`torque_terms` and :func:`gravity_torque`, on the short commands' paths, run numpy.

The formulas: ``docs/internals.md``, "Inverse dynamics".
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import MAX_MAGNITUDE, FloatArray, check_array
from conebot.dynamics.rnea_kernel import _torques, use_kernel, vector
from conebot.dynamics.rnea_numpy import _constants, _rigid_all
from conebot.errors import InputError
from conebot.model._jit import c_array
from conebot.model.arm import Arm
from conebot.model.inertia import Dynamics

__all__ = ["TorqueTerms", "gravity_torque", "inverse_dynamics", "torque_terms"]


def require_dynamics(arm: Arm) -> Dynamics:
    """The arm's inertial model.

    Raises:
        InputError: When the arm has none (its file has no ``[arm.dynamics]`` table).
    """
    if arm.dynamics is None:
        raise InputError(
            f"arm '{arm.name}' ({arm.source}) has no inertial model; add an "
            "[arm.dynamics] table (torque_max_nm at least)"
        )
    return arm.dynamics


class TorqueTerms(NamedTuple):
    """Joint torques split by how they scale when a motion is slowed by k (each (..., 4)).

    Attributes:
        inertial: ``M(q) q̈ + C(q, q̇) q̇`` including the rotors' reflected inertia [N·m]
            (scales as 1/k²).
        viscous: ``b q̇`` [N·m] (scales as 1/k).
        static: ``g(q) + τ_c sign(q̇)`` [N·m] (does not scale).
    """

    inertial: FloatArray
    viscous: FloatArray
    static: FloatArray


def _one_state(
    q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None:
    """One valid state (three (4,) vectors and a float payload) as (1, 4), (1, 4), (1, 4)
    and (1,) arrays with plain comparisons (~2 µs, a third of the general checks); None for
    anything else, which the general path checks (and refuses with its own messages)."""
    if not isinstance(payload, (int, float)):
        return None
    try:
        p = float(payload)
        a, b, c = (np.asarray(x, dtype=np.float64) for x in (q, qd, qdd))
    except (TypeError, ValueError, OverflowError):
        return None
    if not (p >= 0 and math.isfinite(p)):
        return None
    if not a.shape == b.shape == c.shape == (4,):
        return None
    if not all(-MAX_MAGNITUDE <= v <= MAX_MAGNITUDE for v in a.tolist() + b.tolist() + c.tolist()):
        return None
    return a.reshape(1, 4), b.reshape(1, 4), c.reshape(1, 4), np.array([p])


def _inputs(
    arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike
) -> tuple[Dynamics, tuple[int, ...], FloatArray, FloatArray, FloatArray, FloatArray]:
    dyn = require_dynamics(arm)
    one = _one_state(q, qd, qdd, payload)
    if one is not None:
        return dyn, (), *one
    qa, qda, qdda = (check_array(x, 4, n) for x, n in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
    try:
        pa = np.asarray(payload, dtype=np.float64)
        shape = np.broadcast_shapes(qa.shape[:-1], qda.shape[:-1], qdda.shape[:-1], pa.shape)
    except (TypeError, ValueError) as exc:
        raise InputError(f"q, qd, qdd (..., 4) and payload (...) must broadcast: {exc}") from None
    if not np.all((pa >= 0) & np.isfinite(pa)):
        raise InputError.invalid("payload", payload, "finite masses ≥ 0 [kg]", "argument")
    full = (*shape, 4)  # broadcast_to only where needed: it costs more than the arithmetic
    flat = [
        (x if x.shape == full else np.broadcast_to(x, full)).reshape(-1, 4) for x in (qa, qda, qdda)
    ]
    pf = (pa if pa.shape == shape else np.broadcast_to(pa, shape)).reshape(-1)
    return dyn, shape, flat[0], flat[1], flat[2], pf


def torque_terms(
    arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike = 0.0
) -> TorqueTerms:
    """The joint torques of :func:`inverse_dynamics`, split as :class:`TorqueTerms`.

    Args:
        arm: An arm with an inertial model (``arm.dynamics``).
        q: Joint angles (..., 4) [rad].
        qd: Joint velocities (..., 4) [rad/s].
        qdd: Joint accelerations (..., 4) [rad/s²].
        payload: Payload mass (...) [kg], ≥ 0; broadcast against the states.

    Raises:
        InputError: No inertial model, malformed or non-broadcasting inputs, a negative payload.
    """
    dyn, shape, qf, qdf, qddf, pf = _inputs(arm, q, qd, qdd, payload)
    tau = np.empty(qf.shape)
    k, grav = _rigid_all(arm, dyn, qf, qdf, qddf, pf, tau)
    inertial = tau + k.armature * qddf
    visc = k.viscous * qdf
    static = grav + k.coulomb * np.sign(qdf)
    out = (x.reshape(*shape, 4) for x in (inertial, visc, static))
    return TorqueTerms(*out)


def inverse_dynamics(
    arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike = 0.0
) -> FloatArray:
    """Joint torques that produce the motion (q, q̇, q̈) with the payload, by RNEA.

    Gravity, Coriolis and centrifugal terms, link and rotor inertia and joint friction
    (see the module docstring); the torque each motor must give at its joint. Compiled: the
    first call in a process imports numba (≈0.7 s; see :mod:`conebot.dynamics.rnea_kernel`).

    Args:
        arm: An arm with an inertial model (``arm.dynamics``).
        q: Joint angles (..., 4) [rad].
        qd: Joint velocities (..., 4) [rad/s].
        qdd: Joint accelerations (..., 4) [rad/s²].
        payload: Payload mass (...) [kg], ≥ 0; broadcast against the states.

    Returns:
        τ of shape (..., 4) [N·m].

    Raises:
        InputError: No inertial model, malformed or non-broadcasting inputs, a negative payload.

    Example:
        >>> from conebot.config import load_cell
        >>> arm = load_cell("compact").arm
        >>> inverse_dynamics(arm, [0, 0, 0, 0], [0] * 4, [0] * 4).shape
        (4,)
    """
    dyn, shape, qf, qdf, qddf, pf = _inputs(arm, q, qd, qdd, payload)
    tau = np.empty(qf.shape)
    if use_kernel(len(qf)):  # the compiled scalar loop (rnea_kernel.use_kernel: the rule)
        _torques(
            vector(arm, dyn, _constants), c_array(qf), c_array(qdf), c_array(qddf), c_array(pf), tau
        )
        return tau.reshape(*shape, 4)
    k, grav = _rigid_all(arm, dyn, qf, qdf, qddf, pf, tau)
    tau += grav
    tau += k.armature * qddf + k.viscous * qdf
    tau += k.coulomb * np.sign(qdf)
    out: FloatArray = tau.reshape(*shape, 4)
    return out


def gravity_torque(arm: Arm, q: ArrayLike, payload: ArrayLike = 0.0) -> FloatArray:
    """Joint torques (..., 4) [N·m] that hold the arm still at q (..., 4) with the payload."""
    qa = check_array(q, 4, "q")
    zero = np.zeros_like(qa)
    dyn, shape, qf, qdf, qddf, pf = _inputs(arm, qa, zero, zero, payload)
    _, grav = _rigid_all(arm, dyn, qf, qdf, qddf, pf, None)  # q̇ = q̈ = 0: the weights alone
    out: FloatArray = grav.reshape(*shape, 4)
    return out
