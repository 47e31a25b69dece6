"""Forward kinematics, frames and Jacobians of the conebot arm, batched over leading axes.

Closed forms of the DH product for this arm (see :mod:`conebot.model.arm`), written with
the planar kernel of :mod:`conebot.model.planar`: every frame origin is
``(c1·ρ, s1·ρ, d1 + h)``. The generic DH product in :mod:`conebot.model.dh` gives the same
numbers (tested) but is several times slower.

The level-cone relation lives in one place, :func:`~conebot.model.planar.level_q4`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.model.arm import Arm
from conebot.model.planar import (
    cos_sin,
    cos_sin_scalar,
    level_q4,
    pitch,
    tail_sums,
    wrap_angle,
)

__all__ = [
    "CHUNK",
    "fk",
    "frames",
    "jacobian",
    "joint_origins",
    "level_configuration",
    "level_q4",
    "link4_pitch",
    "task_jacobian",
    "tcp_position",
    "tcp_velocity_acceleration",
    "wrap_angle",
]

CHUNK = 8192
"""Batch size processed at once by the batched kernels (keeps temporaries in cache)."""


def level_configuration(arm: Arm, q_task: ArrayLike) -> FloatArray:
    """Full configuration (..., 4) from the independent joints (q1, q2, q3) of shape (..., 3)."""
    qt = check_array(q_task, 3, "q_task")
    q4 = level_q4(arm, qt[..., 1], qt[..., 2])
    return np.concatenate([qt, q4[..., None]], axis=-1)


def link4_pitch(arm: Arm, q: ArrayLike) -> FloatArray:
    """Absolute pitch of link 4 above the horizontal [rad], wrapped to (−π, π]; 0 is level."""
    qa = check_array(q, 4, "q")
    return wrap_angle(pitch(arm, qa[..., 1], qa[..., 2], qa[..., 3]))


def _fk_into(arm: Arm, q: FloatArray, out: FloatArray, buf: FloatArray) -> None:
    """Write T for a chunk q (n, 4) into out (n, 4, 4), through a (16, n) row-major buffer.

    Filling 16 contiguous rows and transposing once is cheaper than 16 strided writes.
    """
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin(arm, q)
    rho, _, _, hs, _, _ = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    h = arm.d1 + hs
    ns4 = -s4
    np.multiply(c1, c4, out=buf[0])
    np.multiply(c1, ns4, out=buf[1])
    buf[2] = s1
    np.multiply(c1, rho, out=buf[3])
    np.multiply(s1, c4, out=buf[4])
    np.multiply(s1, ns4, out=buf[5])
    np.negative(c1, out=buf[6])
    np.multiply(s1, rho, out=buf[7])
    buf[8] = s4
    buf[9] = c4
    buf[11] = h
    out.reshape(-1, 16)[:] = buf.T


def _fk_single(arm: Arm, q: FloatArray) -> FloatArray:
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin_scalar(arm, *q.tolist())
    rho, _, _, hs, _, _ = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    h = arm.d1 + hs
    values = (c1 * c4, -c1 * s4, s1, c1 * rho, s1 * c4, -s1 * s4, -c1, s1 * rho, s4, c4, 0.0, h)
    return np.fromiter((*values, 0.0, 0.0, 0.0, 1.0), np.float64, 16).reshape(4, 4)


def _jacobian_single(arm: Arm, q: FloatArray) -> FloatArray:
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin_scalar(arm, *q.tolist())
    rho, rr3, r4, hh, hh3, h4 = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    values = (
        -s1 * rho,
        -c1 * hh,
        -c1 * hh3,
        -c1 * h4,
        c1 * rho,
        -s1 * hh,
        -s1 * hh3,
        -s1 * h4,
        0.0,
        rho,
        rr3,
        r4,
        0.0,
        s1,
        s1,
        s1,
        0.0,
        -c1,
        -c1,
        -c1,
        1.0,
        0.0,
        0.0,
        0.0,
    )
    return np.fromiter(values, np.float64, 24).reshape(6, 4)


def fk(arm: Arm, q: ArrayLike) -> FloatArray:
    """Tool pose ``T_base_tool`` for joint angles q.

    Args:
        arm: The arm.
        q: Joint angles of shape (..., 4) [rad].

    Returns:
        Homogeneous transforms of shape (..., 4, 4); translation in [m].

    Example:
        >>> from conebot import seed_arm
        >>> fk(seed_arm(), [0, 0, 0, 0])[:3, 3].round(8)
        array([1.41421356, 0.        , 0.58578644])
    """
    qa = check_array(q, 4, "q")
    if qa.ndim == 1:
        return _fk_single(arm, qa)
    flat = qa.reshape(-1, 4)
    n = flat.shape[0]
    out = np.empty((n, 4, 4))
    buf = np.zeros((16, min(n, CHUNK)))
    buf[15] = 1.0  # rows 10, 12, 13, 14 stay 0
    for start in range(0, n, CHUNK):
        stop = min(start + CHUNK, n)
        _fk_into(arm, flat[start:stop], out[start:stop], buf[:, : stop - start])
    return out.reshape(*qa.shape[:-1], 4, 4)


def tcp_position(arm: Arm, q: ArrayLike) -> FloatArray:
    """TCP position (origin of frame 4) of shape (..., 3) [m] for q of shape (..., 4)."""
    qa = check_array(q, 4, "q")
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin(arm, qa)
    rho, _, _, hs, _, _ = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    return np.stack([c1 * rho, s1 * rho, arm.d1 + hs], axis=-1)


def joint_origins(arm: Arm, q: ArrayLike) -> FloatArray:
    """Origins of frames 0..4 in the base frame, shape (..., 5, 3) [m].

    The translation part of :func:`frames`, without the rotations (several times cheaper; a
    single configuration takes a plain-float path).

    Example:
        >>> from conebot import seed_arm
        >>> joint_origins(seed_arm(), [0, 0, 0, 0])[4].round(6).tolist()
        [1.414214, 0.0, 0.585786]
    """
    qa = check_array(q, 4, "q")
    if qa.ndim == 1:
        f1, g1, f2, g2, f3, g3, f4, g4 = cos_sin_scalar(arm, *qa.tolist())
        r0, r34, r4, z0, z34, z4 = tail_sums(arm, f2, g2, f3, g3, f4, g4)
        d1 = arm.d1
        vals = [0.0, 0.0, 0.0, 0.0, 0.0, d1]
        for rr, zz in ((r0 - r34, z0 - z34), (r0 - r4, z0 - z4), (r0, z0)):
            vals += [f1 * rr, g1 * rr, d1 + zz]
        return np.array(vals).reshape(5, 3)
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin(arm, qa)
    rho, rho34, rho4, hs, h34, h4 = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    out = np.zeros((*qa.shape[:-1], 5, 3))
    out[..., 1, 2] = arm.d1
    for i, (r, h) in enumerate(((rho - rho34, hs - h34), (rho - rho4, hs - h4), (rho, hs)), 2):
        out[..., i, 0] = c1 * r
        out[..., i, 1] = s1 * r
        out[..., i, 2] = arm.d1 + h
    return out


def frames(arm: Arm, q: ArrayLike) -> FloatArray:
    """Frames 0..4 in the base frame.

    Args:
        arm: The arm.
        q: Joint angles of shape (..., 4) [rad].

    Returns:
        Poses of shape (..., 5, 4, 4); index 0 is the base frame, 4 the tool.
    """
    qa = check_array(q, 4, "q")
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin(arm, qa)
    rho, rho34, rho4, hs, h34, h4 = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    out = np.zeros((*qa.shape[:-1], 5, 4, 4))
    out[..., :, 3, 3] = 1.0
    out[..., 0, :3, :3] = np.eye(3)
    # frame 1: Rz(q1) Rx(90°), origin (0, 0, d1)
    out[..., 1, 0, 0] = c1
    out[..., 1, 0, 2] = s1
    out[..., 1, 1, 0] = s1
    out[..., 1, 1, 2] = -c1
    out[..., 1, 2, 1] = 1.0
    out[..., 1, 2, 3] = arm.d1
    # frame i's origin is the TCP minus the tail from joint i + 1 on
    origins = ((rho - rho34, hs - h34), (rho - rho4, hs - h4), (rho, hs))
    angles = ((c2, s2), (c3, s3), (c4, s4))
    for i, ((c, s), (r, h)) in enumerate(zip(angles, origins, strict=True), 2):
        F = out[..., i, :, :]
        F[..., 0, 0] = c1 * c
        F[..., 0, 1] = -c1 * s
        F[..., 0, 2] = s1
        F[..., 1, 0] = s1 * c
        F[..., 1, 1] = -s1 * s
        F[..., 1, 2] = -c1
        F[..., 2, 0] = s
        F[..., 2, 1] = c
        F[..., 0, 3] = c1 * r
        F[..., 1, 3] = s1 * r
        F[..., 2, 3] = arm.d1 + h
    return out


def jacobian(arm: Arm, q: ArrayLike) -> FloatArray:
    """Geometric Jacobian of the TCP, shape (..., 6, 4), rows [linear; angular] in base.

    Column i is ``[z_{i-1} × (o_4 − o_{i-1}); z_{i-1}]``. Here ``z_0 = (0, 0, 1)`` and
    ``z_1 = z_2 = z_3 = (sin q1, −cos q1, 0)``, so the columns for joints 2–4 reduce to
    ``(−c1·Δh, −s1·Δh, Δρ)`` with Δρ, Δh the planar offsets from joint i to the TCP.

    Args:
        arm: The arm.
        q: Joint angles of shape (..., 4) [rad].

    Returns:
        J of shape (..., 6, 4): linear rows in [m/rad], angular rows dimensionless.
    """
    qa = check_array(q, 4, "q")
    if qa.ndim == 1:
        return _jacobian_single(arm, qa)
    flat = qa.reshape(-1, 4)
    J = np.zeros((flat.shape[0], 6, 4))
    for start in range(0, flat.shape[0], CHUNK):
        _jacobian_into(arm, flat[start : start + CHUNK], J[start : start + CHUNK])
    return J.reshape(*qa.shape[:-1], 6, 4)


def _jacobian_into(arm: Arm, q: FloatArray, J: FloatArray) -> None:
    """Fill a zeroed chunk J (n, 6, 4) for q (n, 4)."""
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin(arm, q)
    rho, r34, r4, hs, h34, h4 = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    J[..., 0, 0] = -s1 * rho
    J[..., 1, 0] = c1 * rho
    J[..., 5, 0] = 1.0
    for col, (dr, dh) in enumerate(((rho, hs), (r34, h34), (r4, h4)), 1):
        J[..., 0, col] = -c1 * dh
        J[..., 1, col] = -s1 * dh
        J[..., 2, col] = dr
        J[..., 3, col] = s1
        J[..., 4, col] = -c1


def task_jacobian(arm: Arm, q_task: ArrayLike) -> FloatArray:
    """Jacobian of the level-cone task, shape (..., 3, 3).

    Maps the independent joint rates (q̇1, q̇2, q̇3) to the TCP's linear velocity with
    ``q4 = γ − q2 − q3`` (so q̇4 = −q̇2 − q̇3): ``J_task = J_v[:, :3] − J_v[:, 3] ⊗ (0, 1, 1)``.

    Args:
        arm: The arm.
        q_task: Independent joints (q1, q2, q3) of shape (..., 3) [rad].

    Returns:
        Matrix of shape (..., 3, 3) [m/rad].
    """
    q = level_configuration(arm, q_task)
    Jv = jacobian(arm, q)[..., :3, :]
    out = Jv[..., :3].copy()
    out[..., 1] -= Jv[..., 3]
    out[..., 2] -= Jv[..., 3]
    return out


def tcp_velocity_acceleration(
    arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """TCP linear velocity and acceleration in the base frame, each (..., 3).

    Second-order forward kinematics in closed form: with ρ, h the radial and vertical
    coordinates of the TCP in the arm plane (see :func:`fk`),
    ``ẍ = c1·(ρ̈ − q̇1²ρ) − s1·(q̈1·ρ + 2q̇1·ρ̇)`` and likewise for y and z. Equivalent to
    ``J·q̈ + J̇·q̇`` (tested against finite differences and pinocchio).

    Args:
        arm: The arm.
        q: Joint angles (..., 4) [rad].
        qd: Joint velocities (..., 4) [rad/s].
        qdd: Joint accelerations (..., 4) [rad/s²].

    Returns:
        (ṗ, p̈) in [m/s] and [m/s²].
    """
    qa = check_array(q, 4, "q")
    qv = check_array(qd, 4, "qd")
    qa2 = check_array(qdd, 4, "qdd")
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin(arm, qa)
    w2 = qv[..., 1]
    w3 = w2 + qv[..., 2]
    w4 = w3 + qv[..., 3]
    b2 = qa2[..., 1]
    b3 = b2 + qa2[..., 2]
    b4 = b3 + qa2[..., 3]
    rho = tail_sums(arm, c2, s2, c3, s3, c4, s4)[0]
    rho_d = -(arm.a2 * s2 * w2 + arm.a3 * s3 * w3 + arm.a4 * s4 * w4)
    h_d = arm.a2 * c2 * w2 + arm.a3 * c3 * w3 + arm.a4 * c4 * w4
    rho_dd = -(
        arm.a2 * (c2 * w2 * w2 + s2 * b2)
        + arm.a3 * (c3 * w3 * w3 + s3 * b3)
        + arm.a4 * (c4 * w4 * w4 + s4 * b4)
    )
    h_dd = (
        arm.a2 * (c2 * b2 - s2 * w2 * w2)
        + arm.a3 * (c3 * b3 - s3 * w3 * w3)
        + arm.a4 * (c4 * b4 - s4 * w4 * w4)
    )
    w1, b1 = qv[..., 0], qa2[..., 0]
    vel = np.stack([c1 * rho_d - s1 * w1 * rho, s1 * rho_d + c1 * w1 * rho, h_d], axis=-1)
    acc = np.stack(
        [
            c1 * (rho_dd - w1 * w1 * rho) - s1 * (b1 * rho + 2 * w1 * rho_d),
            s1 * (rho_dd - w1 * w1 * rho) + c1 * (b1 * rho + 2 * w1 * rho_d),
            h_dd,
        ],
        axis=-1,
    )
    return vel, acc
