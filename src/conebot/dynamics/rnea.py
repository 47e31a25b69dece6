"""Recursive Newton–Euler inverse dynamics of the DH chain, batched over leading axes.

Written in the base frame (Craig's outward/inward recursions with every vector in base
coordinates, so the frames come from :func:`conebot.model.kinematics.frames` once):

* outward, for links i = 1..4 with joint i turning about z_{i−1} through o_{i−1}:
  ``ω_i = ω_{i−1} + z_{i−1} q̇_i``, ``ω̇_i = ω̇_{i−1} + z_{i−1} q̈_i + ω_{i−1} × z_{i−1} q̇_i``,
  ``a_i = a_{i−1} + ω̇_i × (o_i − o_{i−1}) + ω_i × (ω_i × (o_i − o_{i−1}))`` with ``a_0 = −g``
  (gravity as an upward acceleration of the base), and the centre of mass
  ``a_ci = a_i + ω̇_i × r_i + ω_i × (ω_i × r_i)``, ``r_i = R_i c_i``;
* inward: ``f_i = f_{i+1} + m_i a_ci``, and about o_{i−1}
  ``n_i = n_{i+1} + (o_i − o_{i−1}) × f_{i+1} + (o_i + r_i − o_{i−1}) × m_i a_ci
  + I_i ω̇_i + ω_i × I_i ω_i`` with ``I_i = R_i I_ci R_iᵀ``;
* ``τ_i = z_{i−1}·n_i + G_i² J_r,i q̈_i + b_i q̇_i + τ_c,i sign(q̇_i)``.

The payload (a solid sphere of the current mass at its centre in frame 4) rides on link 4.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.errors import InputError
from conebot.model.arm import Arm
from conebot.model.inertia import Dynamics
from conebot.model.kinematics import frames

__all__ = ["TorqueTerms", "gravity_torque", "inverse_dynamics", "torque_terms"]


def require_dynamics(arm: Arm) -> Dynamics:
    """The arm's inertial model.

    Raises:
        InputError: When the arm has none (its file has no ``[arm.dynamics]`` table).
    """
    if arm.dynamics is None:
        raise InputError(f"arm '{arm.name}' ({arm.source}) has no inertial model; add an "
                         "[arm.dynamics] table (torque_max_nm at least)")  # fmt: skip
    return arm.dynamics


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    out: FloatArray = np.cross(a, b)
    return out


def _rnea(dyn: Dynamics, F: FloatArray, qd: FloatArray, qdd: FloatArray, payload: FloatArray,
          gravity: bool) -> FloatArray:  # fmt: skip
    """Rigid-body joint torques (n, 4) for frames F (n, 5, 4, 4), rates (n, 4), payload (n,)."""
    n = F.shape[0]
    z = F[:, :4, :3, 2]
    o = F[:, :, :3, 3]
    R = F[:, 1:, :3, :3]
    w = np.zeros((n, 3))
    dw = np.zeros((n, 3))
    a = np.zeros((n, 3))
    if gravity:
        a -= np.asarray(dyn.gravity)
    pl = dyn.payload
    masses = [link.mass for link in dyn.links]
    acc, rs, moments = [], [], []
    for i, link in enumerate(dyn.links):
        zq = z[:, i] * qd[:, i : i + 1]
        dw = dw + z[:, i] * qdd[:, i : i + 1] + _cross(w, zq)
        w = w + zq
        p = o[:, i + 1] - o[:, i]
        a = a + _cross(dw, p) + _cross(w, _cross(w, p))
        r = R[:, i] @ np.asarray(link.com)
        Iw = R[:, i] @ link.matrix @ np.swapaxes(R[:, i], -1, -2)
        acc.append(a + _cross(dw, r) + _cross(w, _cross(w, r)))
        rs.append(r)
        moments.append(np.einsum("nij,nj->ni", Iw, dw)
                       + _cross(w, np.einsum("nij,nj->ni", Iw, w)))  # fmt: skip
    # the payload: a solid sphere (isotropic inertia 2/5·m·r²) at its centre in frame 4
    rp = R[:, 3] @ np.asarray(pl.com)
    ap = a + _cross(dw, rp) + _cross(w, _cross(w, rp))  # a is o_4's acceleration here
    fp = payload[:, None] * ap
    np_ = (0.4 * pl.radius**2) * payload[:, None] * dw  # ω × (I ω) = 0 for an isotropic I
    f = fp
    nn = np_ + _cross(rp, fp)  # about o_4
    tau = np.empty((n, 4))
    for i in range(3, -1, -1):
        fb = masses[i] * acc[i]
        lever = o[:, i + 1] - o[:, i]
        nn = nn + _cross(lever, f) + _cross(lever + rs[i], fb) + moments[i]
        f = f + fb
        tau[:, i] = np.einsum("ni,ni->n", z[:, i], nn)
    return tau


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


def _inputs(arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike
            ) -> tuple[Dynamics, tuple[int, ...], FloatArray, FloatArray, FloatArray,
                       FloatArray]:  # fmt: skip
    dyn = require_dynamics(arm)
    qa, qda, qdda = (check_array(x, 4, n) for x, n in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
    try:
        pa = np.asarray(payload, dtype=np.float64)
        shape = np.broadcast_shapes(qa.shape[:-1], qda.shape[:-1], qdda.shape[:-1], pa.shape)
    except (TypeError, ValueError) as exc:
        raise InputError(f"q, qd, qdd (..., 4) and payload (...) must broadcast: {exc}") from None
    if not np.all((pa >= 0) & np.isfinite(pa)):
        raise InputError.invalid("payload", payload, "finite masses ≥ 0 [kg]", "argument")
    flat = [np.broadcast_to(x, (*shape, 4)).reshape(-1, 4) for x in (qa, qda, qdda)]
    return dyn, shape, flat[0], flat[1], flat[2], np.broadcast_to(pa, shape).reshape(-1)


def torque_terms(arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike = 0.0
                 ) -> TorqueTerms:  # fmt: skip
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
    F = frames(arm, qf)
    zero = np.zeros_like(qdf)
    arm_j = np.array([m.armature for m in dyn.motors])
    inertial = _rnea(dyn, F, qdf, qddf, pf, gravity=False) + arm_j * qddf
    grav = _rnea(dyn, F, zero, zero, pf, gravity=True)
    visc = np.array([m.viscous for m in dyn.motors]) * qdf
    static = grav + np.array([m.coulomb for m in dyn.motors]) * np.sign(qdf)
    out = (x.reshape(*shape, 4) for x in (inertial, visc, static))
    return TorqueTerms(*out)


def inverse_dynamics(arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike,
                     payload: ArrayLike = 0.0) -> FloatArray:  # fmt: skip
    """Joint torques that produce the motion (q, q̇, q̈) with the payload, by RNEA.

    Gravity, Coriolis and centrifugal terms, link and rotor inertia and joint friction
    (see the module docstring); the torque each motor must give at its joint.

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
    F = frames(arm, qf)
    tau = _rnea(dyn, F, qdf, qddf, pf, gravity=True)
    for j, m in enumerate(dyn.motors):
        tau[:, j] += m.armature * qddf[:, j] + m.viscous * qdf[:, j]
        tau[:, j] += m.coulomb * np.sign(qdf[:, j])
    out: FloatArray = tau.reshape(*shape, 4)
    return out


def gravity_torque(arm: Arm, q: ArrayLike, payload: ArrayLike = 0.0) -> FloatArray:
    """Joint torques (..., 4) [N·m] that hold the arm still at q (..., 4) with the payload."""
    qa = check_array(q, 4, "q")
    return inverse_dynamics(arm, qa, np.zeros_like(qa), np.zeros_like(qa), payload)
