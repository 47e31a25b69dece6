"""The recursive Newton–Euler recursion in numpy: an arm's inertial model as constant arrays,
and the rigid-body and gravity torques of a batch of states in chunks of :data:`CHUNK`.

The derivation (frame 1's axes, the outward and inward passes, gravity without a second
pass) is :mod:`conebot.dynamics.rnea`'s docstring; that module checks the inputs and adds the
rotors and friction. The compiled scalar loop (:mod:`conebot.dynamics.rnea_kernel`) reads
the same constants (``_constants``).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from conebot._validate import FloatArray
from conebot.model.arm import Arm
from conebot.model.inertia import Dynamics
from conebot.model.planar import cos_sin

CHUNK = 4096
"""Samples handled at once, so that more of a chunk's (bodies, n) temporaries stay in a core's
cache: on the shared 2-core machine 8192 was as fast when it was quiet and up to ~1.6× slower
per state at 10⁵ states when it was loaded."""


class _Constants(NamedTuple):
    """One :class:`Dynamics` as arrays; bodies 0–2 are links 2–4, body 3 the payload."""

    mass: FloatArray  # (3, 1) masses of links 2–4 [kg]
    com: FloatArray  # (3, 4, 1) centres of mass in the bodies' own frames [m]
    inertia: FloatArray  # (3, 3, 3) inertias of links 2–4 about their centres [kg·m²]
    tail_mass: FloatArray  # (2, 1) link masses summed from link 3 and from link 4 on [kg]
    mcz: float  # Σ m·c_z over links 2–4 [kg·m]
    link1: tuple[float, float, float]  # link 1: inertia about joint 1's axis, m·c_z, m·c_x
    sphere: float  # 2/5·r²: the payload sphere's inertia per kilogram [m²]
    up: tuple[float, float, float]  # −g: the base's upward acceleration [m/s²]
    armature: FloatArray  # (4,) G²·J_r [kg·m²]
    viscous: FloatArray  # (4,) b [N·m·s/rad]
    coulomb: FloatArray  # (4,) τ_c [N·m]


def _constants(dyn: Dynamics) -> _Constants:
    """The constants of ``dyn``, cached per (equal) model; built afresh for one that cannot be
    hashed (fields given as lists or arrays instead of tuples)."""
    try:
        return _cached_constants(dyn)
    except TypeError:
        return _build_constants(dyn)


def _build_constants(dyn: Dynamics) -> _Constants:
    first, links = dyn.links[0], dyn.links[1:]
    m = np.array([link.mass for link in links])
    com = np.array([link.com for link in links] + [dyn.payload.com]).T[:, :, None]
    inertia = np.array([link.matrix for link in links])
    # link 1 turns with joint 1 alone: its torque there is (I_yy + m·(c_x² + c_z²))·q̈1
    m1, (cx, _, cz) = first.mass, first.com
    axial = float(first.matrix[1, 1]) + m1 * (cx * cx + cz * cz)
    gx, gy, gz = dyn.gravity
    out = _Constants(
        m[:, None],
        com,
        inertia,
        np.array([[m[1:].sum()], [m[2:].sum()]]),
        float(m @ com[2, :3, 0]),
        (axial, m1 * cz, m1 * cx),
        0.4 * dyn.payload.radius**2,
        (-gx, -gy, -gz),
        np.array([mo.armature for mo in dyn.motors]),
        np.array([mo.viscous for mo in dyn.motors]),
        np.array([mo.coulomb for mo in dyn.motors]),
    )
    for a in out:
        if isinstance(a, np.ndarray):
            a.flags.writeable = False  # shared between calls through the cache
    return out


_cached_constants = functools.lru_cache(maxsize=64)(_build_constants)


def _rigid(
    arm: Arm,
    k: _Constants,
    q: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    payload: FloatArray,
    tau: FloatArray | None,
    tau_g: FloatArray,
) -> None:
    """Rigid-body torques of a chunk (n, 4): ``tau`` without gravity, ``tau_g`` gravity alone.

    Every vector is written in frame 1's axes (``e_x`` radial, ``e_y`` up, ``e_z`` along joints
    2–4), positions from o_1; body b = 0..2 is link b + 2 at o_{b+2}, body 3 the payload at
    o_4; link 1 enters through constants. ``tau`` (None: skipped) and ``tau_g`` are written in
    place.
    """
    n = q.shape[0]
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin(arm, q)
    cs = np.empty((2, 4, n))  # cos and sin of each body frame's angle about e_z
    cs[0, 0], cs[1, 0], cs[0, 1], cs[1, 1], cs[0, 2], cs[1, 2] = c2, s2, c3, s3, c4, s4
    cs[:, 3] = cs[:, 2]
    C, S = cs[0], cs[1]
    lever = cs[:, :3] * np.array([[arm.a2], [arm.a3], [arm.a4]])  # o_{b+2} − o_{b+1}
    o = np.empty((2, 4, n))  # (x, y) of each body's frame origin; all have z = 0
    o[:, 0] = lever[:, 0]
    np.add(o[:, 0], lever[:, 1], out=o[:, 1])
    np.add(o[:, 1], lever[:, 2], out=o[:, 2])
    o[:, 3] = o[:, 2]
    cx, cy, cz = k.com
    rx, ry = C * cx - S * cy, S * cx + C * cy  # R_b c_b; its z is cz
    px, py = o[0] + rx, o[1] + ry  # the centres of mass
    mass = np.empty((4, n))
    mass[:3] = k.mass
    mass[3] = payload
    if tau is not None:
        _inertial(k, qd, qdd, payload, C, S, lever, o, rx, ry, px, py, mass, tau)
    # gravity: τ_j = z_{j−1} · Σ_{b ≥ j} (c_b − o_{j−1}) × m_b·(−g), the bodies' weights alone
    gx, gy, gz = k.up
    ux, uy, uz = c1 * gx + s1 * gy, gz, s1 * gx - c1 * gy  # −g in frame 1's axes
    mx, my = mass * px, mass * py
    _, m1z, m1x = k.link1
    mz = k.mcz + payload * float(cz[3, 0])
    tau_g[:, 0] = ux * (mz + m1z) - uz * (mx.sum(axis=0) + m1x)
    for Y in (mx, my):  # Σ over bodies b ≥ j − 2 for joint j = 2..4, in rows 0..2
        Y[2] += Y[3]
        Y[1] += Y[2]
        Y[0] += Y[1]
    tau_g[:, 1] = uy * mx[0] - ux * my[0]  # o_1 is the origin
    tail = k.tail_mass + payload  # Σ_{b ≥ j − 2} m_b for j = 3, 4
    moment = uy * o[0, :2] - ux * o[1, :2]
    tau_g[:, 2:] = (uy * mx[1:3] - ux * my[1:3] - tail * moment).T


def _inertial(
    k: _Constants,
    qd: FloatArray,
    qdd: FloatArray,
    payload: FloatArray,
    C: FloatArray,
    S: FloatArray,
    lever: FloatArray,
    o: FloatArray,
    rx: FloatArray,
    ry: FloatArray,
    px: FloatArray,
    py: FloatArray,
    mass: FloatArray,
    tau: FloatArray,
) -> None:
    """The torques of the motion without gravity (``a_0 = 0``) into tau (n, 4), in place.

    ``ω_b = (0, q̇1, σ_b)`` and ``ω̇_b = (q̇1·σ_b, q̈1, α_b)`` with σ_b, α_b the sums of q̇, q̈
    over joints 2..b+2; a point at lever r = (x, y, z) from a body's origin accelerates by
    ``(q̈1 z − α y − (q̇1² + σ²) x, α x − σ² y, 2 q̇1 σ y − q̈1 x − q̇1² z)`` more than it.
    """
    n = qd.shape[0]
    qq = np.empty((2, 4, n))  # q̇ and q̈ by joint, contiguous rows
    qq[0], qq[1] = qd.T, qdd.T
    W, A = qq[0, 0], qq[1, 0]
    rate = np.empty((2, 4, n))  # σ_b, α_b
    rate[:, 0] = qq[:, 1]
    np.add(rate[:, 0], qq[:, 2], out=rate[:, 1])
    np.add(rate[:, 1], qq[:, 3], out=rate[:, 2])
    rate[:, 3] = rate[:, 2]
    sig, alp = rate
    W2 = W * W
    sig2 = sig * sig
    spin = sig2 + W2
    cor = (2.0 * W) * sig
    cz = k.com[2]
    # a(o_{b+2}): o_1 is on joint 1's axis (a = 0), then one lever (z = 0) per link 2..4
    ao = np.empty((3, 4, n))
    lx, ly = lever
    ao[0, :3] = -alp[:3] * ly - spin[:3] * lx
    ao[1, :3] = alp[:3] * lx - sig2[:3] * ly
    ao[2, :3] = cor[:3] * ly - A * lx
    ao[:, 1] += ao[:, 0]
    ao[:, 2] += ao[:, 1]
    ao[:, 3] = ao[:, 2]
    # the centres of mass, and their forces m_b·a_cb
    Fx = mass * (ao[0] + A * cz - alp * ry - spin * rx)
    Fy = mass * (ao[1] + alp * rx - sig2 * ry)
    Fz = mass * (ao[2] + cor * ry - A * rx - W2 * cz)
    # links' moments about their centres, in their own frames: I ω̇ + ω × I ω
    C3, S3, s3 = C[:3], S[:3], sig[:3]
    L = np.empty((3, 3, 2, n))  # ω and ω̇ in each link's frame (Rᵀ ω, R a rotation about e_z)
    np.multiply(S3, W, out=L[:, 0, 0])
    np.multiply(C3, W, out=L[:, 1, 0])
    L[:, 2, 0] = s3
    Ws = W * s3
    L[:, 0, 1] = C3 * Ws + S3 * A
    L[:, 1, 1] = C3 * A - S3 * Ws
    L[:, 2, 1] = alp[:3]
    IL = (k.inertia @ L.reshape(3, 3, 2 * n)).reshape(3, 3, 2, n)  # one small GEMM per link
    w, Iw, Idw = L[:, :, 0], IL[:, :, 0], IL[:, :, 1]
    Nx = Idw[:, 0] + w[:, 1] * Iw[:, 2] - w[:, 2] * Iw[:, 1]
    Ny = Idw[:, 1] + w[:, 2] * Iw[:, 0] - w[:, 0] * Iw[:, 2]
    Nz = Idw[:, 2] + w[:, 0] * Iw[:, 1] - w[:, 1] * Iw[:, 0]
    sphere = k.sphere * payload  # the payload: (2/5)·m·r² ω̇, no gyroscopic term
    # τ_1 = e_y · Σ_b (c_b × F_b + N_b) about o_1 (on joint 1's axis), link 1 included
    tau[:, 0] = (
        (cz * Fx - px * Fz).sum(axis=0)
        + (S3 * Nx + C3 * Ny).sum(axis=0)
        + (sphere + k.link1[0]) * A
    )
    # τ_j = e_z · (Σ_{b ≥ j−2} (c_b × F_b + N_b) − o_{j−1} × Σ_{b ≥ j−2} F_b), j = 2..4
    X = np.empty((3, 4, n))
    X[0] = px * Fy - py * Fx
    X[0, :3] += Nz
    X[0, 3] += sphere * alp[3]
    X[1], X[2] = Fx, Fy
    X[:, 2] += X[:, 3]
    X[:, 1] += X[:, 2]
    X[:, 0] += X[:, 1]
    tau[:, 1] = X[0, 0]  # o_1 is the origin
    tau[:, 2:] = (X[0, 1:3] - o[0, :2] * X[2, 1:3] + o[1, :2] * X[1, 1:3]).T


def _rigid_all(
    arm: Arm,
    dyn: Dynamics,
    q: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    payload: FloatArray,
    tau: FloatArray | None,
) -> tuple[_Constants, FloatArray]:
    """:func:`_rigid` over a flat batch (n, 4) in chunks: τ without gravity into ``tau``
    (n, 4) [N·m] unless it is None; returns the constants and the gravity torques (n, 4)."""
    k = _constants(dyn)
    n = q.shape[0]
    grav = np.empty((n, 4))
    for a in range(0, n, CHUNK):
        b = min(a + CHUNK, n)
        _rigid(
            arm,
            k,
            q[a:b],
            qd[a:b],
            qdd[a:b],
            payload[a:b],
            None if tau is None else tau[a:b],
            grav[a:b],
        )
    return k, grav
