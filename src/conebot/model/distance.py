"""Exact signed distances between capsules, spheres, boxes and planes, batched over time.

Every function broadcasts over leading axes (typically time) and returns a
:class:`Distance`: the signed distance [m] (negative when penetrating) and the closest points
on each shape (on the surface; when penetrating, the points of deepest penetration).

* capsule–sphere and capsule–capsule reduce to point–segment and segment–segment distances
  in closed form (Ericson, *Real-Time Collision Detection*, §5.1.9, degenerate cases too:
  :mod:`conebot.model.segment_distance`, with the capsule–sphere distance alone);
* sphere–box is the closed-form point–box signed distance;
* capsule–box minimises the (convex) signed distance of the box along the capsule's axis by
  golden-section search, to 1e-13 of the segment — exact to round-off, and vectorised;
* planes (the floor or the table) are half-spaces with an arbitrary normal.

coal (the maintained successor of FCL) is the ground truth in the tests."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.model.segment_distance import (  # re-exported: the segment kernels
    _dot,
    capsule_sphere_distance,
    closest_on_segment,
    closest_segment_segment,
    segment_parameter,
)
from conebot.model.shapes import Box, Plane

__all__ = [
    "Distance",
    "capsule_box",
    "capsule_box_distance",
    "capsule_capsule",
    "capsule_plane",
    "capsule_sphere",
    "capsule_sphere_distance",
    "closest_on_segment",
    "closest_segment_segment",
    "segment_parameter",
    "sphere_box",
    "sphere_plane",
    "sphere_sphere",
]

GOLDEN_ITERATIONS = 80
"""Golden-section steps for capsule–box: the bracket shrinks by 0.618⁸⁰ ≈ 2e-17."""
_EPS = 1e-300


class Distance(NamedTuple):
    """Signed distance and closest points.

    Attributes:
        distance: Signed distance (...,) [m], negative when the shapes overlap.
        point_a: Closest point on the first shape (..., 3) [m].
        point_b: Closest point on the second shape (..., 3) [m].
    """

    distance: FloatArray
    point_a: FloatArray
    point_b: FloatArray


def _max3(v: FloatArray) -> FloatArray:
    """np.max(v, axis=-1) of (..., 3), exactly, without the (slow) reduction."""
    out: FloatArray = np.maximum(np.maximum(v[..., 0], v[..., 1]), v[..., 2])
    return out


def _normalize(v: FloatArray, fallback: FloatArray) -> FloatArray:
    n = np.sqrt(_dot(v, v))[..., None]
    return np.where(n > 1e-15, v / np.maximum(n, _EPS), fallback)


def _pair(
    pa: FloatArray, ra: ArrayLike, pb: FloatArray, rb: ArrayLike, axis: FloatArray
) -> Distance:
    """Two 'core' closest points → sphere-swept distance; axis used when the cores touch."""
    ra_, rb_ = np.asarray(ra, dtype=np.float64), np.asarray(rb, dtype=np.float64)
    diff = pb - pa
    n = _normalize(diff, axis)
    dist: FloatArray = np.sqrt(_dot(diff, diff)) - ra_ - rb_
    return Distance(dist, pa + ra_[..., None] * n, pb - rb_[..., None] * n)


_UP = np.array([0.0, 0.0, 1.0])


def capsule_sphere(
    a: ArrayLike, b: ArrayLike, r_capsule: ArrayLike, c: ArrayLike, r_sphere: ArrayLike
) -> Distance:
    """Capsule (segment ab, radius) against a sphere (centre c, radius)."""
    _, q = closest_on_segment(c, a, b)
    return _pair(q, r_capsule, np.asarray(c, dtype=np.float64), r_sphere, _UP)


def sphere_sphere(c1: ArrayLike, r1: ArrayLike, c2: ArrayLike, r2: ArrayLike) -> Distance:
    """Sphere against sphere."""
    return _pair(np.asarray(c1, dtype=np.float64), r1, np.asarray(c2, dtype=np.float64), r2, _UP)


def capsule_capsule(
    a1: ArrayLike, b1: ArrayLike, r1: ArrayLike, a2: ArrayLike, b2: ArrayLike, r2: ArrayLike
) -> Distance:
    """Capsule against capsule."""
    c1, c2 = closest_segment_segment(a1, b1, a2, b2)
    return _pair(c1, r1, c2, r2, _UP)


def _point_box(p: FloatArray, box: Box) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Signed distance of points p (..., 3) to a box, the closest surface point, the normal."""
    local = (p - box.center) @ box.rotation  # coordinates along the box axes
    h = box.half
    qv = np.abs(local) - h
    outside = np.sqrt(_dot(np.maximum(qv, 0.0), np.maximum(qv, 0.0)))
    inside = np.minimum(np.max(qv, axis=-1), 0.0)
    sd = outside + inside
    clamped = np.clip(local, -h, h)
    # inside: push to the nearest face
    k = np.argmax(qv, axis=-1)
    face = clamped.copy()
    sign = np.where(np.take_along_axis(local, k[..., None], -1) >= 0, 1.0, -1.0)
    np.put_along_axis(face, k[..., None], sign * h[k][..., None], -1)
    is_in = np.all(qv <= 0, axis=-1)
    surf_local = np.where(is_in[..., None], face, clamped)
    surf = box.center + surf_local @ box.rotation.T
    n_out = _normalize(p - surf, np.zeros(3))
    n_in_local = np.zeros_like(local)
    np.put_along_axis(n_in_local, k[..., None], sign, -1)
    n_in = n_in_local @ box.rotation.T
    normal = np.where(is_in[..., None], n_in, n_out)
    return sd, surf, normal


def point_box_distance(p: ArrayLike, box: Box) -> FloatArray:
    """Signed distance [m] of points p (..., 3) to a box (negative inside), alone: the cheap
    part of :func:`sphere_box` for screens and bounds."""
    local = (np.asarray(p, dtype=np.float64) - box.center) @ box.rotation
    qv = np.abs(local) - box.half
    out = np.maximum(qv, 0.0)
    sd: FloatArray = np.sqrt(_dot(out, out)) + np.minimum(_max3(qv), 0.0)
    return sd


def sphere_box(c: ArrayLike, r: ArrayLike, box: Box) -> Distance:
    """Sphere (centre c, radius r) against a box."""
    ca = np.asarray(c, dtype=np.float64)
    sd, surf, normal = _point_box(ca, box)
    ra = np.asarray(r, dtype=np.float64)
    return Distance(sd - ra, ca - ra[..., None] * normal if ra.ndim else ca - ra * normal, surf)


def _golden(start: FloatArray, dl: FloatArray, half: FloatArray) -> FloatArray:
    """The t ∈ [0, 1] (n,) where the box's signed distance of start + t·dl (n, 3, box frame;
    half extents (n, 3) or (3,)) is least: golden section, then the two ends compared."""
    lo = np.zeros(start.shape[:-1])
    hi = np.ones(start.shape[:-1])
    g = (np.sqrt(5.0) - 1.0) / 2.0

    def f(t: FloatArray) -> FloatArray:  # the signed distance alone (the search's only need)
        qv = np.abs(start + t[..., None] * dl) - half
        out = np.maximum(qv, 0.0)
        sd: FloatArray = np.sqrt(_dot(out, out)) + np.minimum(_max3(qv), 0.0)
        return sd

    x1 = hi - g * (hi - lo)
    x2 = lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(GOLDEN_ITERATIONS):
        left = f1 < f2  # the minimum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        step = g * (hi - lo)
        xn = np.where(left, hi - step, lo + step)
        fn = f(xn)
        x1, x2 = np.where(left, xn, x2), np.where(left, x1, xn)
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
    t = 0.5 * (lo + hi)
    cand = np.stack([t, np.zeros_like(t), np.ones_like(t)], axis=-1)
    vals = np.stack([f(cand[..., i]) for i in range(3)], axis=-1)
    out: FloatArray = np.take_along_axis(cand, np.argmin(vals, axis=-1)[..., None], -1)[..., 0]
    return out


def capsule_box(a: ArrayLike, b: ArrayLike, r: ArrayLike, box: Box) -> Distance:
    """Capsule (segment ab, radius r) against a box: golden-section on the convex profile."""
    aa, ba = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    d = ba - aa
    p = aa + _golden((aa - box.center) @ box.rotation, d @ box.rotation, box.half)[..., None] * d
    sd, surf, normal = _point_box(p, box)
    ra = np.asarray(r, dtype=np.float64)
    rr = ra[..., None] if ra.ndim else ra
    point_a, point_b = p - rr * normal, surf
    # The segment itself enters the box: the signed distance is minus the penetration depth
    # (the shortest translation that separates them, as coal defines it), the smallest
    # support value of the polytope segment − box over its facet normals: the box axes and
    # the normalised cross products of the axes with the segment direction.
    core_in = sd < 0
    if np.any(core_in):
        depth, u = _segment_box_depth(aa, ba, box)
        sd = np.where(core_in, -depth, sd)
        point_a = np.where(core_in[..., None], _support(aa, ba, -u) - rr * u, point_a)
        point_b = np.where(core_in[..., None], _box_support(box, u), point_b)
    return Distance(sd - ra, point_a, point_b)


def capsule_box_distance(
    a: ArrayLike, b: ArrayLike, r: ArrayLike, box: Box | list[Box], which: ArrayLike = 0
) -> FloatArray:
    """:func:`capsule_box`'s signed distance alone [m], the same bits, of capsules with axes
    a, b (n, 3) [m] and radii r (n,) [m] to ``box``, or to ``box[which[k]]`` for a list (every
    box's rows searched together: the contact check's need), (n,)."""
    aa, ba = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    boxes, idx = ([box], np.zeros(len(aa), int)) if isinstance(box, Box) else (box, which)
    idx = np.broadcast_to(np.asarray(idx), aa.shape[:-1])
    start, dl, half = np.empty_like(aa), np.empty_like(aa), np.empty_like(aa)
    rows = [np.flatnonzero(idx == k) for k in range(len(boxes))]
    for k, bx in enumerate(boxes):  # each in its own frame, as capsule_box does
        start[rows[k]] = (aa[rows[k]] - bx.center) @ bx.rotation
        dl[rows[k]], half[rows[k]] = (ba[rows[k]] - aa[rows[k]]) @ bx.rotation, bx.half
    p = aa + _golden(start, dl, half)[..., None] * (ba - aa)
    sd = np.empty(aa.shape[:-1])
    for k, bx in enumerate(boxes):
        sd[rows[k]] = point_box_distance(p[rows[k]], bx)
        core_in = np.flatnonzero(sd[rows[k]] < 0)
        if core_in.size:
            i = rows[k][core_in]
            sd[i] = -_segment_box_depth(aa[i], ba[i], bx)[0]
    out: FloatArray = sd - np.asarray(r, dtype=np.float64)
    return out


def _support(a: FloatArray, b: FloatArray, u: FloatArray) -> FloatArray:
    """Support point of segment ab in direction u."""
    return np.where((_dot(a, u) >= _dot(b, u))[..., None], a, b)


def _box_support(box: Box, u: FloatArray) -> FloatArray:
    """Support point of the box in direction u."""
    return box.center + (np.where(u @ box.rotation >= 0, 1.0, -1.0) * box.half) @ box.rotation.T


def _segment_box_depth(a: FloatArray, b: FloatArray, box: Box) -> tuple[FloatArray, FloatArray]:
    """Penetration depth of segment ab into the box, and the separating direction (unit)."""
    axes = box.rotation.T  # rows: box axes
    d = b - a
    cands = [axes[k] * np.ones_like(a) for k in range(3)]
    for k in range(3):
        c = np.cross(np.broadcast_to(axes[k], d.shape), d)
        cands.append(_normalize(c, axes[k] * np.ones_like(a)))
    best = np.full(a.shape[:-1], np.inf)
    best_u = np.zeros_like(a)
    for u0 in cands:
        for u in (u0, -u0):
            # f(u) = h_S(u) + h_{-B}(u) = max(u·a, u·b) − u·c + Σ h_i |u·e_i|
            val = (
                np.maximum(_dot(u, a), _dot(u, b))
                - _dot(u, box.center)
                + np.abs(u @ box.rotation) @ box.half
            )
            better = val < best
            best = np.where(better, val, best)
            best_u = np.where(better[..., None], u, best_u)
    return best, best_u


def capsule_plane(a: ArrayLike, b: ArrayLike, r: ArrayLike, plane: Plane) -> Distance:
    """Capsule against the half-space boundary ``n·x = offset``."""
    aa, ba = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    da = _dot(aa, plane.normal) - plane.offset
    db = _dot(ba, plane.normal) - plane.offset
    p = np.where((da <= db)[..., None], aa, ba)
    dmin = np.minimum(da, db)
    ra = np.asarray(r, dtype=np.float64)
    rn = (ra[..., None] if ra.ndim else ra) * plane.normal
    return Distance(dmin - ra, p - rn, p - dmin[..., None] * plane.normal)


def sphere_plane(c: ArrayLike, r: ArrayLike, plane: Plane) -> Distance:
    """Sphere against the half-space boundary."""
    ca = np.asarray(c, dtype=np.float64)
    return capsule_plane(ca, ca, r, plane)
