"""Closed-form inverse kinematics of the level-cone task: every branch, single and batched.

The task is always the level cone: put the TCP at p = (x, y, z) with link 4 horizontal
(4 equations, 4 unknowns).

**Closed form.** With link 4 level, the TCP is ``(c1·ρ, s1·ρ, z)`` where ``ρ = ρ3 + a4``, so the
wrist centre (origin of frame 3) sits ``a4`` before the TCP along the radial direction.
``q1 = atan2(y, x)`` (*front*, ρ = +R) or ``q1 + π`` (*back*, reaching over the base, ρ = −R).
The wrist relative to joint 2 is then ``(u, v) = (ρ − a4, z − d1)`` and links 2–3 are a planar
2R chain with elbow angle ``e = q3 − π/2 − γ``:
``tan²(e/2) = ((a2 + a3)² − D²) / (D² − (a2 − a3)²)``, with D = |(u, v)|. Both factors are
formed as products of sums and differences, so nothing cancels near the stretched or folded
elbow (``acos`` of the cosine law loses ~1e-11 m there). Up to four solutions.

Failure convention: see :mod:`conebot.ik.solution`.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from math import atan2, cos, hypot, pi, sin, sqrt
from time import perf_counter

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import MAX_MAGNITUDE, FloatArray, check_array
from conebot.errors import InputError, UnreachableError
from conebot.ik.solution import IkSolution
from conebot.model._jit import c_array, kernel
from conebot.model.arm import Arm
from conebot.model.kinematics import tcp_position
from conebot.model.planar import TWO_PI, pitch, wrap_angle

BRANCHES: tuple[str, ...] = (
    "front-elbow-up",
    "front-elbow-down",
    "back-elbow-up",
    "back-elbow-down",
)
"""Closed-form branch names, in the order of :func:`ik_batch`'s second axis."""

HALF_PI = 0.5 * math.pi
REACH_TOL_M = 1e-12
"""A wrist this close [m] outside the annulus is treated as on its boundary (round-off)."""
BASE_AXIS_TOL_M = 1e-12
"""A target this close [m] to the base axis has an undefined q1 (taken from q_ref or 0)."""
IK_CHUNK = 1024
"""Targets per chunk of :func:`ik_batch`: its stage buffers (19 floats a target) stay in cache."""
CLOSED_FORM_TOL_M = 1e-9
"""A closed-form solution is reported converged when FK confirms it to this [m] and [rad]."""
_FU, _FD, _BU, _BD = BRANCHES
_F64 = np.dtype(np.float64)
_PACK8, _PACK16 = struct.Struct("8d").pack, struct.Struct("16d").pack  # 2 or 4 solutions' q


def workspace_excess(arm: Arm, p: ArrayLike) -> FloatArray:
    """Euclidean distance [m] from p (..., 3) to the level-cone workspace, (...,); 0 inside.

    The workspace is rotationally symmetric about the base axis; in a meridian plane with
    signed radius it is the union of two annuli (front and back) of radii |a2 − a3| and
    a2 + a3 centred at (±a4, d1), so the distance to it is exact.
    """
    pa = check_array(p, 3, "p")
    R = np.hypot(pa[..., 0], pa[..., 1])
    v = pa[..., 2] - arm.d1
    lo, hi = abs(arm.a2 - arm.a3), arm.a2 + arm.a3
    out = np.full(R.shape, np.inf)
    for u in (R - arm.a4, -R - arm.a4):
        D = np.hypot(u, v)
        out = np.minimum(out, np.maximum(np.maximum(D - hi, lo - D), 0.0))
    return out


def _rewrap(x: float) -> float:
    """:func:`~conebot.model.planar.wrap_angle` for a float known to be outside (−π, π]."""
    w = x - TWO_PI * round(x / TWO_PI)
    return w + TWO_PI if w <= -math.pi else w


def _unmet(perr: float, pp: float) -> str:
    """The note of a solution whose FK check fails the tolerance."""
    return f"did not converge: residual {perr:.3g} m, pitch {pp:.3g} rad"


def _distance(q: FloatArray, ref: list[float]) -> float:
    """Wrapped joint-space distance [rad] of q (4,) to ref (4 floats), as ``wrap_angle`` does."""
    (k1, k2, k3, k4), (r1, r2, r3, r4) = q.tolist(), ref
    w1, w2, w3, w4 = k1 - r1, k2 - r2, k3 - r3, k4 - r4
    w1 = w1 if -pi < w1 <= pi else _rewrap(w1)
    w2 = w2 if -pi < w2 <= pi else _rewrap(w2)
    w3 = w3 if -pi < w3 <= pi else _rewrap(w3)
    w4 = w4 if -pi < w4 <= pi else _rewrap(w4)
    return sqrt(w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4)


def ik(arm: Arm, p: ArrayLike, *, q_ref: ArrayLike | None = None) -> tuple[IkSolution, ...]:
    """All closed-form level-cone solutions for the TCP position p.

    Args:
        arm: The arm.
        p: TCP position (3,) [m].
        q_ref: Optional reference configuration (4,) [rad]; solutions are sorted by wrapped
            distance to it, and it supplies q1 when p is on the base axis.

    Returns:
        Up to four solutions (fewer where the elbow is stretched or folded and branches
        coincide), each FK-verified. Sorted by distance to ``q_ref`` if given, else in
        :data:`BRANCHES` order.

    Raises:
        InputError: If p or q_ref is malformed or not finite.
        UnreachableError: If p is outside the workspace; the message says by how far.

    Example:
        >>> from conebot import seed_arm
        >>> sols = ik(seed_arm(), [0.5, 0.2, 1.3])
        >>> [s.branch for s in sols]
        ['front-elbow-up', 'front-elbow-down', 'back-elbow-up', 'back-elbow-down']
        >>> max(s.position_error_m for s in sols) < 1e-12
        True
    """
    t0 = perf_counter()
    if type(p) is np.ndarray and p.dtype is _F64 and p.shape == (3,):
        pa = p  # the common call: skip the conversion, keep the range check below
    else:
        pa = check_array(p, 3, "p")
        if pa.ndim != 1:
            raise InputError(f"p must have shape (3,), got {pa.shape}; use ik_batch for batches")
    x, y, z = pa.tolist()
    M = MAX_MAGNITUDE
    if not (-M <= x <= M and -M <= y <= M and -M <= z <= M):
        check_array(pa, 3, "p")  # raises, naming the bad value
    ref = None
    if q_ref is not None:
        if type(q_ref) is np.ndarray and q_ref.dtype is _F64 and q_ref.shape == (4,):
            ref = q_ref.tolist()  # like p: no conversion, the same range check
            if not all(-M <= r <= M for r in ref):
                check_array(q_ref, 4, "q_ref")  # raises, naming the bad value
        else:
            ra = check_array(q_ref, 4, "q_ref")
            if ra.ndim != 1:
                raise InputError(f"q_ref must have shape (4,), got {ra.shape}")
            ref = ra.tolist()
    R = hypot(x, y)
    note = ""
    if R <= BASE_AXIS_TOL_M:
        q1 = ref[0] if ref is not None else 0.0
        note = f"on the base axis: q1 is undefined, taken as {q1:.6g} rad from " + (
            "q_ref" if ref is not None else "the default 0"
        )
    else:
        q1 = atan2(y, x)
    # Plain floats and one loop body (a numpy call costs more than a branch's arithmetic);
    # angles already in (−π, π] skip the call of wrap_angle (it would return them unchanged).
    d1, a2, a3, a4, g = arm.d1, arm.a2, arm.a3, arm.a4, arm.gamma
    v, na2, hp, wrap, tol = z - d1, -a2, HALF_PI, _rewrap, CLOSED_FORM_TOL_M
    (lo1, lo2, lo3, lo4), (hi1, hi2, hi3, hi4) = arm.limits.position_min, arm.limits.position_max
    flat: list[float] = []  # the q of every branch, packed into one buffer at the end
    rows: list[tuple[str, bool, float, float, bool, str]] = []
    hi, lo = a2 + a3, abs(a2 - a3)
    for base, u, up, down in ((q1, R - a4, _FU, _FD), (q1 + pi, -R - a4, _BU, _BD)):
        # the elbow magnitude |e| ≥ 0 for the wrist distance D (or out of reach)
        D = hypot(u, v)
        outer, inner = (hi - D) * (hi + D), (D - lo) * (D + lo)
        if outer < 0.0:
            if D - hi > REACH_TOL_M:
                continue
            outer = 0.0
        if inner < 0.0:
            if lo - D > REACH_TOL_M:
                continue
            inner = 0.0
        if outer == 0.0 and inner == 0.0:  # a2 = a3 and D = 0: wrist on joint 2
            emag = pi
        else:
            emag = 2.0 * atan2(sqrt(outer), sqrt(inner))
        at = atan2(v, u)
        b1 = base if -pi < base <= pi else wrap(base)
        c1, s1 = cos(b1), sin(b1)  # FK of the reported q1, shared by both elbows
        in1 = lo1 <= b1 <= hi1
        beta = atan2(a3 * sin(emag), a2 + a3 * cos(emag))  # for e = −|e| it is −beta
        # e < 0 puts the elbow above the shoulder-wrist line when the wrist is in front of
        # joint 2 (u ≥ 0); behind it the sign flips. Elbow down is e → −e, beta → −beta.
        e, sb = (-emag, -beta) if u >= 0 else (emag, beta)
        for q2, q3, name in ((at - sb - hp, e + hp + g, up), (at + sb - hp, -e + hp + g, down)):
            q4 = g - q2 - q3  # level_q4
            b2 = q2 if -pi < q2 <= pi else wrap(q2)
            b3 = q3 if -pi < q3 <= pi else wrap(q3)
            b4 = q4 if -pi < q4 <= pi else wrap(q4)
            # FK-verify the wrapped q: the planar kernel (cos_sin_scalar, tail_sums, pitch)
            p3 = b2 + b3 - g
            p4 = p3 + b4
            rr = na2 * sin(b2) + (a3 * cos(p3) + a4 * cos(p4))
            hh = a2 * cos(b2) + (a3 * sin(p3) + a4 * sin(p4))
            ex, ey, ez = c1 * rr - x, s1 * rr - y, d1 + hh - z
            pt = b2 + b3 + b4 - g
            perr = sqrt(ex * ex + ey * ey + ez * ez)
            pp = abs(pt if -pi < pt <= pi else wrap(pt))
            flat += (b1, b2, b3, b4)
            ok = perr <= tol and pp <= tol
            inside = in1 and lo2 <= b2 <= hi2 and lo3 <= b3 <= hi3 and lo4 <= b4 <= hi4
            rows.append((name, inside, perr, pp, ok, note or ("" if ok else _unmet(perr, pp))))
    if not rows:
        raise UnreachableError(
            (x, y, z), float(workspace_excess(arm, pa)), arm.name,
            (abs(arm.a2 - arm.a3), arm.a2 + arm.a3),
        )  # fmt: skip
    # Each side gives both elbows, so 2 or 4 solutions: their q are read-only views of one
    # buffer (np.frombuffer of bytes is read-only without a flags call, and costs half of
    # np.array of the list); unrolled, since a loop over the rows cost ~1 µs more.
    new, S = tuple.__new__, IkSolution
    sols: tuple[IkSolution, ...]
    if len(rows) == 4:
        Q = np.frombuffer(_PACK16(*flat))
        (
            (n0, w0, e0, p0, c0, m0),
            (n1, w1, e1, p1, c1, m1),
            (n2, w2, e2, p2, c2, m2),
            (n3, w3, e3, p3, c3, m3),
        ) = rows
        dt = perf_counter() - t0
        sols = (new(S, (Q[0:4], n0, w0, e0, p0, c0, 0, dt, m0)),
                new(S, (Q[4:8], n1, w1, e1, p1, c1, 0, dt, m1)),
                new(S, (Q[8:12], n2, w2, e2, p2, c2, 0, dt, m2)),
                new(S, (Q[12:16], n3, w3, e3, p3, c3, 0, dt, m3)))  # fmt: skip
    else:
        Q = np.frombuffer(_PACK8(*flat))
        (n0, w0, e0, p0, c0, m0), (n1, w1, e1, p1, c1, m1) = rows
        dt = perf_counter() - t0
        sols = (new(S, (Q[0:4], n0, w0, e0, p0, c0, 0, dt, m0)),
                new(S, (Q[4:8], n1, w1, e1, p1, c1, 0, dt, m1)))  # fmt: skip
    if ref is not None:
        return tuple(sorted(sols, key=lambda s: _distance(s.q, ref)))
    return sols


@dataclass(frozen=True, slots=True)
class IkBatch:
    """Closed-form solutions for a batch of targets of shape (...,).

    Attributes:
        q: Solutions (..., 4, 4): target, branch (:data:`BRANCHES` order), joint [rad].
            Entries of invalid branches are NaN.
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
def _ik_prepare(P: FloatArray, geo: FloatArray, Y: FloatArray, X: FloatArray,
                aux: FloatArray) -> None:  # fmt: skip  # pragma: no cover - compiled by numba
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
def _ik_finish(A: FloatArray, aux: FloatArray, geo: FloatArray, qmin: FloatArray,
               qmax: FloatArray, Q: FloatArray, valid: np.ndarray,
               within: np.ndarray) -> None:  # fmt: skip  # pragma: no cover - numba
    """Stage 2 of a chunk: from the arctan2 values A (7, n), fill Q (n, 4, 4) (NaN where a
    branch does not exist), valid (n, 4) and within (n, 4), in :data:`BRANCHES` order."""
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
    """Vectorised closed-form IK: the batch twin of :func:`ik`, for targets P (..., 3) [m].

    Branches follow :data:`BRANCHES`; on the base axis q1 is taken as 0. Unreachable targets
    have ``valid`` all False (no exception: check ``valid.any(axis=-1)``).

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
    return IkBatch(Q.reshape(*lead, 4, 4), valid.reshape(*lead, 4), within.reshape(*lead, 4),
                   perr.reshape(*lead, 4), perr_pitch.reshape(*lead, 4))  # fmt: skip
