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


Vec = tuple[FloatArray, FloatArray, FloatArray]
"""A batch of 3-vectors as its three components, each (n,) (contiguous: fast elementwise)."""


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(*vs: Vec) -> Vec:
    return (sum(v[0] for v in vs), sum(v[1] for v in vs), sum(v[2] for v in vs))  # type: ignore[return-value]


def _scale(s: FloatArray | float, v: Vec) -> Vec:
    return (s * v[0], s * v[1], s * v[2])


def _rot(R: list[list[FloatArray]], v: Vec, transpose: bool = False) -> Vec:
    """R·v (or Rᵀ·v) for a batch of rotations given as 3×3 component arrays."""
    if transpose:
        return tuple(R[0][i] * v[0] + R[1][i] * v[1] + R[2][i] * v[2]  # type: ignore[return-value]
                     for i in range(3))  # fmt: skip
    return tuple(R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2]  # type: ignore[return-value]
                 for i in range(3))  # fmt: skip


def _const(M: FloatArray, v: Vec) -> Vec:
    """A constant 3×3 matrix times a batch of vectors."""
    return tuple(M[i, 0] * v[0] + M[i, 1] * v[1] + M[i, 2] * v[2]  # type: ignore[return-value]
                 for i in range(3))  # fmt: skip


def _rnea(dyn: Dynamics, F: FloatArray, qd: FloatArray, qdd: FloatArray, payload: FloatArray,
          gravity: bool) -> FloatArray:  # fmt: skip
    """Rigid-body joint torques (n, 4) for frames F (n, 5, 4, 4), rates (n, 4), payload (n,)."""
    n = F.shape[0]
    comp = np.ascontiguousarray(np.moveaxis(F[:, :, :3, :], 0, -1))  # (5, 3, 4, n)
    z: list[Vec] = [(comp[i, 0, 2], comp[i, 1, 2], comp[i, 2, 2]) for i in range(4)]
    o: list[Vec] = [(comp[i, 0, 3], comp[i, 1, 3], comp[i, 2, 3]) for i in range(5)]
    Rs = [[[comp[i, r, c] for c in range(3)] for r in range(3)] for i in range(1, 5)]
    zero = np.zeros(n)
    w: Vec = (zero, zero, zero)
    dw: Vec = (zero, zero, zero)
    g = dyn.gravity if gravity else (0.0, 0.0, 0.0)
    a: Vec = (zero - g[0], zero - g[1], zero - g[2])
    qdT, qddT = np.ascontiguousarray(qd.T), np.ascontiguousarray(qdd.T)
    acc, rs, moments = [], [], []
    for i, link in enumerate(dyn.links):
        zq = _scale(qdT[i], z[i])
        dw = _add(dw, _scale(qddT[i], z[i]), _cross(w, zq))
        w = _add(w, zq)
        p = _add(o[i + 1], _scale(-1.0, o[i]))
        a = _add(a, _cross(dw, p), _cross(w, _cross(w, p)))
        com = link.com
        R = Rs[i]
        r = tuple(R[k][0] * com[0] + R[k][1] * com[1] + R[k][2] * com[2] for k in range(3))
        rs.append(r)
        acc.append(_add(a, _cross(dw, r), _cross(w, _cross(w, r))))  # type: ignore[arg-type]
        Ic = link.matrix
        Iw_dw = _rot(R, _const(Ic, _rot(R, dw, transpose=True)))
        Iw_w = _rot(R, _const(Ic, _rot(R, w, transpose=True)))
        moments.append(_add(Iw_dw, _cross(w, Iw_w)))
    # the payload: a solid sphere (isotropic inertia 2/5·m·r²) at its centre in frame 4
    pl = dyn.payload
    R4 = Rs[3]
    rp = tuple(R4[k][0] * pl.com[0] + R4[k][1] * pl.com[1] + R4[k][2] * pl.com[2]
               for k in range(3))  # fmt: skip
    ap = _add(a, _cross(dw, rp), _cross(w, _cross(w, rp)))  # type: ignore[arg-type]  # a: o_4's
    f = _scale(payload, ap)
    nn = _add(_scale((0.4 * pl.radius**2) * payload, dw), _cross(rp, f))  # type: ignore[arg-type]
    tau = np.empty((n, 4))
    for i in range(3, -1, -1):
        fb = _scale(dyn.links[i].mass, acc[i])
        lever = _add(o[i + 1], _scale(-1.0, o[i]))
        nn = _add(nn, _cross(lever, f), _cross(_add(lever, rs[i]), fb), moments[i])  # type: ignore[arg-type]
        f = _add(f, fb)
        tau[:, i] = z[i][0] * nn[0] + z[i][1] * nn[1] + z[i][2] * nn[2]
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
