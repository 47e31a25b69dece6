"""Distances to segments in closed form: the point–segment and segment–segment kernels
(Ericson, *Real-Time Collision Detection*, §5.1.9, degenerate cases too), and the signed
distance alone of capsules to spheres, the hot path of the continuous check and the SSM
monitor.

A capsule is a segment swept by a radius and a sphere a point swept by one, so these are the
cores of every capsule and sphere distance in :mod:`conebot.model.distance` (which gives
them with their closest points, and re-exports these).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray

DISTANCE_CHUNK = 8192
"""Results per chunk of :func:`capsule_sphere_distance` (its temporaries then stay in cache)."""


def _dot(u: FloatArray, v: FloatArray) -> FloatArray:
    out: FloatArray = np.einsum("...i,...i->...", u, v)
    return out


def segment_parameter(p: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """The point–segment kernel: t ∈ [0, 1] of the point of segment ab closest to p, (...,).

    Written per component (no einsum, no temporaries): every capsule–sphere distance in
    conebot goes through it (``_segment_terms``).
    """
    return _segment_terms(p, a, b)[0]


def _segment_terms(p: FloatArray, a: FloatArray, b: FloatArray) -> tuple[FloatArray, ...]:
    """(t, wx, wy, wz, ux, uy, uz): the segment parameter, w = p − a and u = b − a."""
    ux, uy, uz = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1], b[..., 2] - a[..., 2]
    wx, wy, wz = p[..., 0] - a[..., 0], p[..., 1] - a[..., 1], p[..., 2] - a[..., 2]
    uu = ux * ux + uy * uy + uz * uz
    t: FloatArray = np.clip((wx * ux + wy * uy + wz * uz) / np.where(uu > 0, uu, 1.0), 0.0, 1.0)
    return t, wx, wy, wz, ux, uy, uz


def closest_on_segment(p: ArrayLike, a: ArrayLike, b: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Parameter t ∈ [0, 1] and point of segment ab closest to p; each (...,), (..., 3)."""
    pa, aa, ba = (np.asarray(x, dtype=np.float64) for x in (p, a, b))
    t = segment_parameter(pa, aa, ba)
    return t, aa + t[..., None] * (ba - aa)


def closest_segment_segment(
    a1: ArrayLike, b1: ArrayLike, a2: ArrayLike, b2: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Closest points of segments a1b1 and a2b2 (Ericson §5.1.9), each (..., 3)."""
    p1, q1, p2, q2 = (np.asarray(x, dtype=np.float64) for x in (a1, b1, a2, b2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    c, bb = _dot(d1, r), _dot(d1, d2)
    tiny = 1e-30
    denom = a * e - bb * bb
    safe_a = np.where(a > tiny, a, 1.0)
    safe_e = np.where(e > tiny, e, 1.0)
    # general case: s from the unclamped solution (0 when parallel), clamped
    s = np.where(
        denom > tiny * np.maximum(a * e, tiny),
        (bb * f - c * e) / np.where(denom > 0, denom, 1.0),
        0.0,
    )
    s = np.clip(s, 0.0, 1.0)
    t = (bb * s + f) / safe_e
    # t outside [0, 1]: clamp it and recompute s
    s = np.where(
        t < 0,
        np.clip(-c / safe_a, 0.0, 1.0),
        np.where(t > 1, np.clip((bb - c) / safe_a, 0.0, 1.0), s),
    )
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments (points)
    first_point = a <= tiny
    second_point = e <= tiny
    s = np.where(first_point, 0.0, s)
    t = np.where(first_point & ~second_point, np.clip(f / safe_e, 0.0, 1.0), t)
    s = np.where(second_point & ~first_point, np.clip(-c / safe_a, 0.0, 1.0), s)
    t = np.where(second_point, 0.0, t)
    return p1 + s[..., None] * d1, p2 + t[..., None] * d2


def capsule_sphere_distance(
    a: ArrayLike, b: ArrayLike, r_capsule: ArrayLike, c: ArrayLike, r_sphere: ArrayLike
) -> FloatArray:
    """Signed distance only (no closest points) of capsules to spheres, broadcasting.

    The hot path of the continuous check and the SSM monitor: the same kernel as
    :func:`capsule_sphere` (:func:`segment_parameter`), without the closest points — about
    5× faster on long batches. A sphere is a capsule with a = b. Long batches run in chunks
    of about :data:`DISTANCE_CHUNK` results along the first axis, so that the dozen
    temporaries stay in cache (results are the same bits as in one piece).

    Args:
        a: Capsule axis start points (..., 3) [m].
        b: Capsule axis end points (..., 3) [m].
        r_capsule: Capsule radii (...) [m].
        c: Sphere centres (..., 3) [m].
        r_sphere: Sphere radii (...) [m].

    Returns:
        The signed distances, the broadcast shape of the inputs' leading axes [m].
    """
    aa, ba, ca = (np.asarray(x, dtype=np.float64) for x in (a, b, c))
    rc = np.asarray(r_capsule, dtype=np.float64)
    rs = np.asarray(r_sphere, dtype=np.float64)
    lead = np.broadcast_shapes(aa.shape[:-1], ba.shape[:-1], ca.shape[:-1], rc.shape, rs.shape)
    inner = math.prod(lead[1:])
    if not lead or lead[0] * inner <= DISTANCE_CHUNK:
        return _capsule_sphere(aa, ba, rc, ca, rs)
    out = np.empty(lead)
    step = max(1, DISTANCE_CHUNK // max(inner, 1))
    nd = len(lead)

    def part(x: FloatArray, point: int, sl: slice) -> FloatArray:
        # an input spanning the first axis is sliced; one broadcast along it is kept whole
        spans = x.ndim - point == nd and x.shape[0] == lead[0] and lead[0] != 1
        return x[sl] if spans else x

    for start in range(0, lead[0], step):
        sl = slice(start, start + step)
        out[sl] = _capsule_sphere(
            part(aa, 1, sl), part(ba, 1, sl), part(rc, 0, sl), part(ca, 1, sl), part(rs, 0, sl)
        )
    return out


def _capsule_sphere(
    a: FloatArray, b: FloatArray, rc: FloatArray, c: FloatArray, rs: FloatArray
) -> FloatArray:
    """:func:`capsule_sphere_distance` on one chunk."""
    t, wx, wy, wz, ux, uy, uz = _segment_terms(c, a, b)
    ex = wx - t * ux
    ey = wy - t * uy
    ez = wz - t * uz
    out: FloatArray = np.sqrt(ex * ex + ey * ey + ez * ez) - rc - rs
    return out
