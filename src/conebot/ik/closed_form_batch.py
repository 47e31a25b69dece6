"""The closed form for arrays of targets: :func:`ik_batch`, in two compiled stages.

The formulas of :mod:`conebot.ik.closed_form`, chunk by chunk: a kernel forms the arguments of
the seven arctan2 of each target, numpy's SIMD ``arctan2`` evaluates them, a second kernel
turns them into the four branches, wrapped and checked against the joint limits; batched FK
verifies them (``verify``). Unreachable targets have no valid branch (no exception).

The two tolerances of the closed form live here, beside the kernels that compile them in:
numba's on-disk cache checks only a kernel's own source file (:mod:`conebot.model._jit`), so a
tolerance changed in another file would leave a stale kernel. :func:`~conebot.ik.closed_form.ik`
imports them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.model._jit import c_array, kernel
from conebot.model.arm import Arm
from conebot.model.kinematics import tcp_position
from conebot.model.planar import pitch, wrap_angle

REACH_TOL_M = 1e-12
"""A wrist this close [m] outside the annulus is treated as on its boundary (round-off)."""
BASE_AXIS_TOL_M = 1e-12
"""A target this close [m] to the base axis has an undefined q1 (taken from q_ref or 0)."""
IK_CHUNK = 1024
"""Targets per chunk of :func:`ik_batch`: its stage buffers (19 floats a target) stay in cache."""


@dataclass(frozen=True, slots=True)
class IkBatch:
    """Closed-form solutions for a batch of targets of shape (...,).

    Attributes:
        q: Solutions (..., 4, 4): target, branch (:data:`~conebot.ik.closed_form.BRANCHES`
            order), joint [rad]. Entries of invalid branches are NaN.
        valid: Mask (..., 4): the branch exists (target reachable by it).
        within_limits: Mask (..., 4): valid and within the position limits.
        position_error_m: (..., 4) FK-verified position errors (NaN where invalid, and
            everywhere, as a read-only broadcast, when ``verify=False``).
        pitch_error_rad: (..., 4) FK-verified pitch errors (NaN likewise).
    """

    q: FloatArray
    valid: np.ndarray
    within_limits: np.ndarray
    position_error_m: FloatArray
    pitch_error_rad: FloatArray


@kernel
def _ik_prepare(
    P: FloatArray, geo: FloatArray, Y: FloatArray, X: FloatArray, aux: FloatArray
) -> None:  # pragma: no cover - compiled by numba
    """Stage 1 of a chunk: the arguments (Y, X) (7, n) of its seven arctan2 and aux (5, n).

    Rows: q1 = atan2(y, x); then for the front and the back side |e|/2 = atan2(so, si),
    β = atan2(a3·sin|e|, a2 + a3·cos|e|) and the wrist direction atan2(v, u). aux = (R, u
    front, u back, D front, D back). No sin/cos anywhere: with so = √((a2+a3)² − D²) and
    si = √(D² − (a2−a3)²), cos|e| and sin|e| follow rationally from the half-angle tangent
    so/si.
    """
    d1, a2, a3, a4 = geo[0], geo[1], geo[2], geo[3]
    lo, hi = abs(a2 - a3), a2 + a3
    for n in range(P.shape[0]):
        x, y, z = P[n, 0], P[n, 1], P[n, 2]
        R = math.sqrt(x * x + y * y)
        v = z - d1
        Y[0, n], X[0, n] = y, x
        aux[0, n] = R
        for k in range(2):
            u = (R if k == 0 else -R) - a4
            D = math.sqrt(u * u + v * v)
            so2 = max((hi - D) * (hi + D), 0.0)
            si2 = max((D - lo) * (D + lo), 0.0)
            so, si = math.sqrt(so2), math.sqrt(si2)
            s2 = so2 + si2  # = 4·a2·a3 up to round-off, never 0 for a2, a3 > 0
            cos_e = (si2 - so2) / s2
            sin_e = 2.0 * so * si / s2
            r = 1 + 3 * k
            Y[r, n], X[r, n] = so, si
            Y[r + 1, n], X[r + 1, n] = a3 * sin_e, a2 + a3 * cos_e
            Y[r + 2, n], X[r + 2, n] = v, u
            aux[1 + k, n], aux[3 + k, n] = u, D


@kernel
def _ik_finish(
    A: FloatArray,
    aux: FloatArray,
    geo: FloatArray,
    qmin: FloatArray,
    qmax: FloatArray,
    Q: FloatArray,
    valid: np.ndarray,
    within: np.ndarray,
) -> None:  # pragma: no cover - numba
    """Stage 2 of a chunk: from the arctan2 values A (7, n), fill Q (n, 4, 4) (NaN where a
    branch does not exist), valid (n, 4) and within (n, 4), in ``BRANCHES`` order."""
    a2, a3, g = geo[1], geo[2], geo[4]
    lo, hi = abs(a2 - a3), a2 + a3
    pi, two_pi, half_pi = math.pi, 2.0 * math.pi, 0.5 * math.pi
    b = np.empty(4)
    for n in range(A.shape[1]):
        q1 = A[0, n] if aux[0, n] > BASE_AXIS_TOL_M else 0.0
        for k in range(2):
            r = 1 + 3 * k
            emag, beta, at = 2.0 * A[r, n], A[r + 1, n], A[r + 2, n] - half_pi
            u, D = aux[1 + k, n], aux[3 + k, n]
            ok = (D - hi <= REACH_TOL_M) and (lo - D <= REACH_TOL_M)
            front = u >= 0
            for j in range(2):  # elbow up, down: e = sign·|e|
                sign = -1.0 if front == (j == 0) else 1.0
                q2 = at - sign * beta
                q3 = sign * emag + (half_pi + g)
                b[0], b[1], b[2], b[3] = q1 + pi if k == 1 else q1, q2, q3, g - q2 - q3
                inside = True
                for i in range(4):  # planar.wrap_angle (a no-op inside), then the limits
                    w = b[i]
                    if not -pi < w <= pi:
                        w = w - two_pi * np.rint(w / two_pi)
                        w = w + two_pi if w <= -pi else w
                    b[i] = w
                    inside = inside and qmin[i] <= w <= qmax[i]
                col = 2 * k + j
                for i in range(4):
                    Q[n, col, i] = b[i] if ok else np.nan
                valid[n, col] = ok
                within[n, col] = ok and inside


def ik_batch(arm: Arm, P: ArrayLike, *, verify: bool = True) -> IkBatch:
    """Vectorised closed-form IK: the batch twin of :func:`~conebot.ik.closed_form.ik`, for
    targets P (..., 3) [m].

    Branches follow :data:`~conebot.ik.closed_form.BRANCHES`; on the base axis q1 is taken as
    0. Unreachable targets have ``valid`` all False (no exception: check
    ``valid.any(axis=-1)``).

    Args:
        arm: The arm.
        P: Targets (..., 3) [m].
        verify: Compute FK-verified errors (costs one batched FK per branch).

    Example:
        >>> from conebot import seed_arm
        >>> ik_batch(seed_arm(), np.zeros((2, 5, 3))).q.shape
        (2, 5, 4, 4)
    """
    Pa = check_array(P, 3, "P")
    lead = Pa.shape[:-1]
    flat = Pa.reshape(-1, 3)
    n = flat.shape[0]
    Q = np.empty((n, 4, 4))
    valid = np.empty((n, 4), dtype=bool)
    within = np.empty((n, 4), dtype=bool)
    if verify:
        perr, perr_pitch = np.full((n, 4), np.nan), np.full((n, 4), np.nan)
    else:  # nothing measured: one read-only NaN broadcast, not 64 bytes per target to write
        perr = perr_pitch = np.broadcast_to(np.nan, (n, 4))
    geo = np.array([arm.d1, arm.a2, arm.a3, arm.a4, arm.gamma])
    qmin, qmax = np.array(arm.limits.position_min), np.array(arm.limits.position_max)
    buffers: dict[int, tuple[FloatArray, ...]] = {}  # C-contiguous, one set per chunk length
    for start in range(0, n, IK_CHUNK):
        stop = min(start + IK_CHUNK, n)
        k = stop - start
        if k not in buffers:
            buffers[k] = (np.empty((7, k)), np.empty((7, k)), np.empty((7, k)), np.empty((5, k)))
        Y, X, A, aux = buffers[k]
        Pc = c_array(flat[start:stop])
        _ik_prepare(Pc, geo, Y, X, aux)
        np.arctan2(Y, X, out=A)  # numpy's arctan2 is SIMD, numba's is not
        _ik_finish(A, aux, geo, qmin, qmax, Q[start:stop], valid[start:stop], within[start:stop])
        if verify:  # chunk by chunk: a few hundred bytes of temporaries per target, not per batch
            qv = np.nan_to_num(Q[start:stop])
            e = np.linalg.norm(tcp_position(arm, qv) - Pc[:, None, :], axis=-1)
            ep = np.abs(wrap_angle(pitch(arm, qv[..., 1], qv[..., 2], qv[..., 3])))
            ok = valid[start:stop]
            perr[start:stop][ok] = e[ok]
            perr_pitch[start:stop][ok] = ep[ok]
    return IkBatch(
        Q.reshape(*lead, 4, 4),
        valid.reshape(*lead, 4),
        within.reshape(*lead, 4),
        perr.reshape(*lead, 4),
        perr_pitch.reshape(*lead, 4),
    )
