"""Forward kinematics, frames and Jacobians of the conebot arm, batched over leading axes.

Closed forms of the DH product for this arm (see :mod:`conebot.arm`). With
``φ2 = q2 + π/2``, ``φ3 = q2 + q3 − γ`` and ``φ4 = q2 + q3 + q4 − γ`` (absolute link
angles in the arm's vertical plane) every frame origin is ``(c1·ρ, s1·ρ, h)`` with
``ρ``, ``h`` the planar sums ``Σ a_k cos φ_k`` and ``d1 + Σ a_k sin φ_k``. The generic DH
product in :mod:`conebot.dh` gives the same numbers (tested) but is several times slower.

The level-cone relation lives in one place, :func:`level_q4`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.arm import Arm

TWO_PI = 2.0 * np.pi
CHUNK = 8192
"""Batch size processed at once by the batched kernels (keeps temporaries in cache)."""


def level_q4(arm: Arm, q2: ArrayLike, q3: ArrayLike) -> FloatArray:
    """Joint 4 angle that keeps link 4 (and the cone) level: ``q4 = γ − q2 − q3``.

    The absolute pitch of link 4 is ``q2 + q3 + q4 − γ``. (The paper's
    ``π/2 − γ − q2 − q3`` agrees only for γ = π/4.)

    Example:
        >>> from conebot import seed_arm
        >>> float(level_q4(seed_arm(), 0.0, 0.0))
        0.7853981633974483
    """
    return arm.gamma - np.asarray(q2, dtype=np.float64) - np.asarray(q3, dtype=np.float64)


def level_configuration(arm: Arm, q_task: ArrayLike) -> FloatArray:
    """Full configuration (..., 4) from the independent joints (q1, q2, q3) of shape (..., 3)."""
    qt = check_array(q_task, 3, "q_task")
    q4 = level_q4(arm, qt[..., 1], qt[..., 2])
    return np.concatenate([qt, q4[..., None]], axis=-1)


def link4_pitch(arm: Arm, q: ArrayLike) -> FloatArray:
    """Absolute pitch of link 4 above the horizontal [rad], wrapped to (−π, π]; 0 is level."""
    qa = check_array(q, 4, "q")
    phi = qa[..., 1] + qa[..., 2] + qa[..., 3] - arm.gamma
    return wrap_angle(phi)


def wrap_angle(x: ArrayLike) -> FloatArray:
    """Wrap angles to (−π, π]."""
    xa = np.asarray(x, dtype=np.float64)
    w = xa - TWO_PI * np.rint(xa / TWO_PI)  # rint is SIMD; np.mod is ~5x slower
    return np.where(w <= -np.pi, w + TWO_PI, w)


def sincos(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(cos x, sin x) from one half-angle tangent: ``t = tan(x/2)``.

    ``cos x = 2/(1 + t²) − 1`` and ``sin x = t · 2/(1 + t²)``. numpy vectorises ``tan`` for
    float64 with SIMD but not ``sin``/``cos`` (on this project's CI machine one tan costs
    ~3 ns against ~20 ns each for sin and cos), so this is ~5× faster for large batches.
    Accurate to a few ulp (tested against np.cos/np.sin): at x = π, t ≈ 1.6e16 and the forms
    still give (−1, 1.2e−16); t never overflows because |tan| of a double stays below ~1e17.
    """
    t = np.tan(0.5 * x)
    k = 2.0 / (1.0 + t * t)
    return k - 1.0, t * k


def _planar(arm: Arm, q: FloatArray) -> tuple[FloatArray, ...]:
    """c1, s1 and the (cos, sin) of the absolute link angles φ2, φ3, φ4 for a batch."""
    q2 = q[..., 1]
    p3 = q2 + q[..., 2] - arm.gamma
    c1, s1 = sincos(q[..., 0])
    cq2, sq2 = sincos(q2)
    c3, s3 = sincos(p3)
    c4, s4 = sincos(p3 + q[..., 3])
    return (c1, s1, -sq2, cq2, c3, s3, c4, s4)


def _fk_into(arm: Arm, q: FloatArray, out: FloatArray, buf: FloatArray) -> None:
    """Write T for a chunk q (n, 4) into out (n, 4, 4), through a (16, n) row-major buffer.

    Filling 16 contiguous rows and transposing once is cheaper than 16 strided writes.
    """
    c1, s1, c2, s2, c3, s3, c4, s4 = _planar(arm, q)
    rho = arm.a2 * c2 + arm.a3 * c3 + arm.a4 * c4
    h = arm.d1 + arm.a2 * s2 + arm.a3 * s3 + arm.a4 * s4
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
    q1, q2, q3, q4 = q.tolist()
    c1, s1 = math.cos(q1), math.sin(q1)
    p3 = q2 + q3 - arm.gamma
    p4 = p3 + q4
    c4, s4 = math.cos(p4), math.sin(p4)
    rho = -arm.a2 * math.sin(q2) + arm.a3 * math.cos(p3) + arm.a4 * c4
    h = arm.d1 + arm.a2 * math.cos(q2) + arm.a3 * math.sin(p3) + arm.a4 * s4
    values = (c1 * c4, -c1 * s4, s1, c1 * rho, s1 * c4, -s1 * s4, -c1, s1 * rho, s4, c4, 0.0, h)
    return np.fromiter((*values, 0.0, 0.0, 0.0, 1.0), np.float64, 16).reshape(4, 4)


def _jacobian_single(arm: Arm, q: FloatArray) -> FloatArray:
    q1, q2, q3, q4 = q.tolist()
    c1, s1 = math.cos(q1), math.sin(q1)
    p3 = q2 + q3 - arm.gamma
    p4 = p3 + q4
    r2, h2 = -arm.a2 * math.sin(q2), arm.a2 * math.cos(q2)
    r3, h3 = arm.a3 * math.cos(p3), arm.a3 * math.sin(p3)
    r4, h4 = arm.a4 * math.cos(p4), arm.a4 * math.sin(p4)
    rho, hh, rr3, hh3 = r2 + r3 + r4, h2 + h3 + h4, r3 + r4, h3 + h4
    values = (
        -s1 * rho, -c1 * hh, -c1 * hh3, -c1 * h4,
        c1 * rho, -s1 * hh, -s1 * hh3, -s1 * h4,
        0.0, rho, rr3, r4,
        0.0, s1, s1, s1,
        0.0, -c1, -c1, -c1,
        1.0, 0.0, 0.0, 0.0,
    )  # fmt: skip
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
    c1, s1, c2, s2, c3, s3, c4, s4 = _planar(arm, qa)
    rho = arm.a2 * c2 + arm.a3 * c3 + arm.a4 * c4
    h = arm.d1 + arm.a2 * s2 + arm.a3 * s3 + arm.a4 * s4
    return np.stack([c1 * rho, s1 * rho, h], axis=-1)


def frames(arm: Arm, q: ArrayLike) -> FloatArray:
    """Frames 0..4 in the base frame.

    Args:
        arm: The arm.
        q: Joint angles of shape (..., 4) [rad].

    Returns:
        Poses of shape (..., 5, 4, 4); index 0 is the base frame, 4 the tool.
    """
    qa = check_array(q, 4, "q")
    c1, s1, c2, s2, c3, s3, c4, s4 = _planar(arm, qa)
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
    rho = np.zeros_like(c1)
    h = np.full_like(c1, arm.d1)
    for i, (a, c, s) in enumerate(((arm.a2, c2, s2), (arm.a3, c3, s3), (arm.a4, c4, s4)), 2):
        rho = rho + a * c
        h = h + a * s
        F = out[..., i, :, :]
        F[..., 0, 0] = c1 * c
        F[..., 0, 1] = -c1 * s
        F[..., 0, 2] = s1
        F[..., 1, 0] = s1 * c
        F[..., 1, 1] = -s1 * s
        F[..., 1, 2] = -c1
        F[..., 2, 0] = s
        F[..., 2, 1] = c
        F[..., 0, 3] = c1 * rho
        F[..., 1, 3] = s1 * rho
        F[..., 2, 3] = h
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
    c1, s1, c2, s2, c3, s3, c4, s4 = _planar(arm, q)
    r2, r3, r4 = arm.a2 * c2, arm.a3 * c3, arm.a4 * c4
    h2, h3, h4 = arm.a2 * s2, arm.a3 * s3, arm.a4 * s4
    rho = r2 + r3 + r4
    J[..., 0, 0] = -s1 * rho
    J[..., 1, 0] = c1 * rho
    J[..., 5, 0] = 1.0
    for col, (dr, dh) in enumerate(((rho, h2 + h3 + h4), (r3 + r4, h3 + h4), (r4, h4)), 1):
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
    c1, s1, c2, s2, c3, s3, c4, s4 = _planar(arm, qa)
    w2 = qv[..., 1]
    w3 = w2 + qv[..., 2]
    w4 = w3 + qv[..., 3]
    b2 = qa2[..., 1]
    b3 = b2 + qa2[..., 2]
    b4 = b3 + qa2[..., 3]
    rho = arm.a2 * c2 + arm.a3 * c3 + arm.a4 * c4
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
