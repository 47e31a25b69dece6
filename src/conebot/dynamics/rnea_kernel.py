"""The RNEA of :mod:`conebot.dynamics.rnea` as one compiled scalar loop over the states.

The batched numpy path costs ≈100 numpy calls a chunk whatever its size (~270 µs for one
state); ``_torques`` is the same planar recursion written state by state, in the numpy path's
order, so the two agree to a few ulp (tested to :data:`KERNEL_REL` of the largest torque, and
against pinocchio). **When it runs** (:func:`use_kernel`, the one dispatch rule): every
:func:`inverse_dynamics <conebot.dynamics.rnea.inverse_dynamics>` call with at least one state;
``torque_terms`` and ``gravity_torque`` stay numpy, so the short commands never import numba
(``tests/cli/test_no_numba.py``).

Why, and what it was measured to cost: ``docs/internals.md``, "Inverse dynamics".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from conebot._validate import FloatArray
from conebot.model._jit import kernel

if TYPE_CHECKING:  # pragma: no cover
    from conebot.model.arm import Arm
    from conebot.model.inertia import Dynamics

KERNEL_REL = 1e-12
"""How close the kernel is to the numpy path, relative to the largest torque."""


def use_kernel(states: int) -> bool:
    """The dispatch rule: whether :func:`~conebot.dynamics.rnea.inverse_dynamics` of ``states``
    states runs the compiled kernel (see the module docstring for why).

    Args:
        states: The number of states in the (flattened) batch.

    Returns:
        True when there is at least one state (an empty batch loads nothing).
    """
    return states > 0


def vector(arm: Arm, dyn: Dynamics, constants: Callable[[Dynamics], Any]) -> FloatArray:
    """The kernel's constant vector for an arm and its inertial model: a2, a3, a4, γ, masses
    (3), centres (4 × 3), inertias (3 × 9), the tail masses (2), Σ m c_z, link 1 (3), the
    sphere factor, −g (3), armature, viscous and Coulomb (4 each), from ``constants(dyn)``
    (:func:`conebot.dynamics.rnea_numpy._constants`).

    The last arm's vector is kept by identity (arms are frozen; hashing one costs ~5 µs, more
    than the kernel); another arm's is built afresh (~10 µs).
    """
    global _LAST
    last = _LAST  # one tuple, rebound whole: a thread never sees another arm's vector
    if last[0] is arm and last[1] is dyn:
        out: FloatArray = last[2]
        return out
    k = constants(dyn)
    parts = [
        np.array([arm.a2, arm.a3, arm.a4, arm.gamma]),
        k.mass.ravel(),
        k.com[:, :, 0].T.ravel(),
        k.inertia.ravel(),
        k.tail_mass.ravel(),
        np.array([k.mcz, *k.link1, k.sphere, *k.up]),
        k.armature,
        k.viscous,
        k.coulomb,
    ]
    out = np.concatenate([np.asarray(p, dtype=np.float64) for p in parts])
    _LAST = (arm, dyn, out)
    return out


_LAST: tuple[Any, Any, Any] = (None, None, None)
"""(arm, its inertial model, their vector) of the last call (by identity)."""
_MASS, _COM, _INERTIA, _TAIL, _MCZ, _LINK1, _SPHERE, _UP = 4, 7, 19, 46, 48, 49, 52, 53
_ARMATURE, _VISCOUS, _COULOMB = 56, 60, 64
"""Offsets into the constant vector (:func:`vector`)."""


@kernel
def _torques(
    K: FloatArray,
    q: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    payload: FloatArray,
    out: FloatArray,
) -> None:  # pragma: no cover - compiled by numba
    """τ (n, 4) [N·m] of the n states q, qd, qdd (n, 4) with payloads (n,) into out."""
    gamma = K[3]
    C, S, lx, ly = np.empty(4), np.empty(4), np.empty(3), np.empty(3)
    ox, oy, rx, ry, px, py = (
        np.empty(4),
        np.empty(4),
        np.empty(4),
        np.empty(4),
        np.empty(4),
        np.empty(4),
    )
    mass, sig, alp = np.empty(4), np.empty(4), np.empty(4)
    Fx, Fy, Fz, X0, X1, X2 = (
        np.empty(4),
        np.empty(4),
        np.empty(4),
        np.empty(4),
        np.empty(4),
        np.empty(4),
    )
    aox, aoy, aoz, mx, my = np.empty(4), np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    for n in range(q.shape[0]):
        P = payload[n]
        # cos_sin with planar.sincos: cos x = 2/(1 + t²) − 1, sin x = t·2/(1 + t²), t = tan(x/2)
        q2 = q[n, 1]
        p3 = q2 + q[n, 2] - gamma
        p4 = p3 + q[n, 3]
        t = math.tan(0.5 * q[n, 0])
        h = 2.0 / (1.0 + t * t)
        c1, s1 = h - 1.0, t * h
        t = math.tan(0.5 * q2)
        h = 2.0 / (1.0 + t * t)
        C[0], S[0] = -(t * h), h - 1.0
        t = math.tan(0.5 * p3)
        h = 2.0 / (1.0 + t * t)
        C[1], S[1] = h - 1.0, t * h
        t = math.tan(0.5 * p4)
        h = 2.0 / (1.0 + t * t)
        C[2], S[2] = h - 1.0, t * h
        C[3], S[3] = C[2], S[2]
        for b in range(3):
            lx[b], ly[b] = C[b] * K[b], S[b] * K[b]  # a2, a3, a4 are K[0..2]
        ox[0], oy[0] = lx[0], ly[0]
        ox[1], oy[1] = ox[0] + lx[1], oy[0] + ly[1]
        ox[2], oy[2] = ox[1] + lx[2], oy[1] + ly[2]
        ox[3], oy[3] = ox[2], oy[2]
        for b in range(4):
            cx, cy = K[_COM + 3 * b], K[_COM + 1 + 3 * b]
            rx[b], ry[b] = C[b] * cx - S[b] * cy, S[b] * cx + C[b] * cy
            px[b], py[b] = ox[b] + rx[b], oy[b] + ry[b]
            mass[b] = K[_MASS + b] if b < 3 else P
        # the motion without gravity (rnea_numpy._inertial)
        W, A = qd[n, 0], qdd[n, 0]
        sig[0], alp[0] = qd[n, 1], qdd[n, 1]
        sig[1], alp[1] = sig[0] + qd[n, 2], alp[0] + qdd[n, 2]
        sig[2], alp[2] = sig[1] + qd[n, 3], alp[1] + qdd[n, 3]
        sig[3], alp[3] = sig[2], alp[2]
        W2 = W * W
        for b in range(3):
            s2 = sig[b] * sig[b]
            aox[b] = -alp[b] * ly[b] - (s2 + W2) * lx[b]
            aoy[b] = alp[b] * lx[b] - s2 * ly[b]
            aoz[b] = (2.0 * W) * sig[b] * ly[b] - A * lx[b]
        for b in range(1, 3):
            aox[b] += aox[b - 1]
            aoy[b] += aoy[b - 1]
            aoz[b] += aoz[b - 1]
        aox[3], aoy[3], aoz[3] = aox[2], aoy[2], aoz[2]
        sphere = K[_SPHERE] * P
        tau0 = 0.0
        nsum = 0.0
        for b in range(4):
            cz = K[_COM + 2 + 3 * b]
            s2 = sig[b] * sig[b]
            Fx[b] = mass[b] * (aox[b] + A * cz - alp[b] * ry[b] - (s2 + W2) * rx[b])
            Fy[b] = mass[b] * (aoy[b] + alp[b] * rx[b] - s2 * ry[b])
            Fz[b] = mass[b] * (aoz[b] + (2.0 * W) * sig[b] * ry[b] - A * rx[b] - W2 * cz)
            tau0 = tau0 + (cz * Fx[b] - px[b] * Fz[b]) if b > 0 else cz * Fx[b] - px[b] * Fz[b]
            X0[b], X1[b], X2[b] = px[b] * Fy[b] - py[b] * Fx[b], Fx[b], Fy[b]
            if b == 3:
                X0[b] += sphere * alp[3]
                continue
            # the link's moment about its centre in its own frame: I ω̇ + ω × I ω
            Ws = W * sig[b]
            w0, w1, w2 = S[b] * W, C[b] * W, sig[b]
            d0, d1, d2 = C[b] * Ws + S[b] * A, C[b] * A - S[b] * Ws, alp[b]
            i = _INERTIA + 9 * b
            Iw0 = K[i] * w0 + K[i + 1] * w1 + K[i + 2] * w2
            Iw1 = K[i + 3] * w0 + K[i + 4] * w1 + K[i + 5] * w2
            Iw2 = K[i + 6] * w0 + K[i + 7] * w1 + K[i + 8] * w2
            Id0 = K[i] * d0 + K[i + 1] * d1 + K[i + 2] * d2
            Id1 = K[i + 3] * d0 + K[i + 4] * d1 + K[i + 5] * d2
            Id2 = K[i + 6] * d0 + K[i + 7] * d1 + K[i + 8] * d2
            Nx = Id0 + w1 * Iw2 - w2 * Iw1
            Ny = Id1 + w2 * Iw0 - w0 * Iw2
            X0[b] += Id2 + w0 * Iw1 - w1 * Iw0
            nsum = nsum + (S[b] * Nx + C[b] * Ny) if b > 0 else S[b] * Nx + C[b] * Ny
        tau0 = tau0 + nsum + (sphere + K[_LINK1]) * A
        for b in range(2, -1, -1):
            X0[b] += X0[b + 1]
            X1[b] += X1[b + 1]
            X2[b] += X2[b + 1]
        # gravity (rnea_numpy._rigid): the bodies' weights alone
        gx, gy, gz = K[_UP], K[_UP + 1], K[_UP + 2]
        ux, uy, uz = c1 * gx + s1 * gy, gz, s1 * gx - c1 * gy
        for b in range(4):
            mx[b], my[b] = mass[b] * px[b], mass[b] * py[b]
        mz = K[_MCZ] + P * K[_COM + 11]
        msum = ((mx[0] + mx[1]) + mx[2]) + mx[3]
        g0 = ux * (mz + K[_LINK1 + 1]) - uz * (msum + K[_LINK1 + 2])
        for b in range(2, -1, -1):
            mx[b] += mx[b + 1]
            my[b] += my[b + 1]
        g1 = uy * mx[0] - ux * my[0]
        g2 = uy * mx[1] - ux * my[1] - (K[_TAIL] + P) * (uy * ox[0] - ux * oy[0])
        g3 = uy * mx[2] - ux * my[2] - (K[_TAIL + 1] + P) * (uy * ox[1] - ux * oy[1])
        rigid = (
            tau0,
            X0[0],
            X0[1] - ox[0] * X2[1] + oy[0] * X1[1],
            X0[2] - ox[1] * X2[2] + oy[1] * X1[2],
        )
        grav = (g0, g1, g2, g3)
        for j in range(4):
            v = qd[n, j]
            sign = 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)
            motor = K[_ARMATURE + j] * qdd[n, j] + K[_VISCOUS + j] * v
            out[n, j] = ((rigid[j] + grav[j]) + motor) + K[_COULOMB + j] * sign
