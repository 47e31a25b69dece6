"""Closed-form inverse kinematics of the level-cone task: every branch, single and batched.

The task: the TCP at p = (x, y, z) with link 4 horizontal (4 equations, 4 unknowns).
**Closed form.** With link 4 level, the TCP is ``(c1·ρ, s1·ρ, z)`` where ``ρ = ρ3 + a4``, so the
wrist centre (origin of frame 3) sits ``a4`` before the TCP along the radial direction.
``q1 = atan2(y, x)`` (*front*, ρ = +R) or ``q1 + π`` (*back*, reaching over the base, ρ = −R).
The wrist relative to joint 2 is then ``(u, v) = (ρ − a4, z − d1)`` and links 2–3 are a planar
2R chain with elbow angle ``e = q3 − π/2 − γ``:
``tan²(e/2) = ((a2 + a3)² − D²) / (D² − (a2 − a3)²)``, with D = |(u, v)|. Both factors are
formed as products of sums and differences, so nothing cancels near the stretched or folded
elbow (``acos`` of the cosine law loses ~1e-11 m there). Up to four solutions.

Failure convention: see :mod:`conebot.ik.solution`. The same closed form for arrays of
targets, compiled, is :func:`~conebot.ik.closed_form_batch.ik_batch`.
"""

from __future__ import annotations

import math
import struct
from math import atan2, cos, hypot, pi, sin, sqrt
from time import perf_counter

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import MAX_MAGNITUDE, FloatArray, check_array
from conebot.errors import InputError, UnreachableError
from conebot.ik.closed_form_batch import BASE_AXIS_TOL_M, REACH_TOL_M
from conebot.ik.solution import IkSolution
from conebot.model.arm import Arm
from conebot.model.planar import TWO_PI

BRANCHES: tuple[str, ...] = (
    "front-elbow-up",
    "front-elbow-down",
    "back-elbow-up",
    "back-elbow-down",
)
"""Closed-form branch names, in the order of the second axis of
:func:`~conebot.ik.closed_form_batch.ik_batch`."""

HALF_PI = 0.5 * math.pi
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
            (x, y, z),
            float(workspace_excess(arm, pa)),
            arm.name,
            (abs(arm.a2 - arm.a3), arm.a2 + arm.a3),
        )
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
        sols = (
            new(S, (Q[0:4], n0, w0, e0, p0, c0, 0, dt, m0)),
            new(S, (Q[4:8], n1, w1, e1, p1, c1, 0, dt, m1)),
            new(S, (Q[8:12], n2, w2, e2, p2, c2, 0, dt, m2)),
            new(S, (Q[12:16], n3, w3, e3, p3, c3, 0, dt, m3)),
        )
    else:
        Q = np.frombuffer(_PACK8(*flat))
        (n0, w0, e0, p0, c0, m0), (n1, w1, e1, p1, c1, m1) = rows
        dt = perf_counter() - t0
        sols = (
            new(S, (Q[0:4], n0, w0, e0, p0, c0, 0, dt, m0)),
            new(S, (Q[4:8], n1, w1, e1, p1, c1, 0, dt, m1)),
        )
    if ref is not None:
        return tuple(sorted(sols, key=lambda s: _distance(s.q, ref)))
    return sols
