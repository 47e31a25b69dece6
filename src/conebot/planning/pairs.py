"""The pairs a contact check measures, and their signed distances at given configurations.

Shapes: links 1..4 are capsules between consecutive frame origins; the cone is a sphere at the
TCP. Pairs: every shape against every moving sphere and box; links 2–4 and the cone against
the floor (link 1 stands on it); self-collision of link 4 and the cone against link 1 (the
base column); adjacent links are never paired. :mod:`conebot.planning.contacts` turns these
distances into a continuous-time check.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.distance import (
    capsule_box_distance,
    capsule_sphere_distance,
    closest_segment_segment,
    point_box_distance,
    segment_parameter,
    sphere_sphere,
)
from conebot.model.kinematics import joint_origins
from conebot.model.shapes import MovingSphere
from conebot.planning.cell import Cell

SHAPES = ("link1", "link2", "link3", "link4", "cone")
"""The robot's shapes, in the order pairs index them."""
SELF_PAIRS = (("link4", "link1"), ("cone", "link1"))
"""Self-collision pairs (adjacent links are never paired)."""
FAR = 1e9
"""Distance reported for an obstacle that does not exist at that time [m]."""


@dataclass(frozen=True, slots=True)
class Pair:
    """A checked pair: a robot shape and an obstacle (sphere, box, floor or a link)."""

    shape: str
    obstacle: str
    kind: str  # "sphere", "box", "floor", "self"
    index: int  # index into the obstacle list of that kind (or of SHAPES for self)


def make_pairs(cell: Cell, spheres: Sequence[MovingSphere]) -> list[Pair]:
    """Every pair the check covers (see the module docstring)."""
    pairs = []
    for s in SHAPES:
        for k, sp in enumerate(spheres):
            pairs.append(Pair(s, sp.name, "sphere", k))
        for k, b in enumerate(cell.geometry.boxes):
            pairs.append(Pair(s, b.name, "box", k))
        if cell.geometry.floor is not None and s != "link1":
            pairs.append(Pair(s, "floor", "floor", 0))
    for s, o in SELF_PAIRS:
        pairs.append(Pair(s, o, "self", SHAPES.index(o)))
    return pairs


def _link_ends(origins: FloatArray, i: int) -> tuple[FloatArray, FloatArray]:
    """Axis ends of link i (0-based: frame origins i and i + 1), each (m, 3) [m]."""
    return origins[:, i], origins[:, i + 1]


def pair_distances(
    cell: Cell, pairs: Sequence[Pair], spheres: Sequence[MovingSphere], t: FloatArray,
    q: FloatArray,
) -> FloatArray:  # fmt: skip
    """Signed distances (len(t), len(pairs)) at times t with configurations q (len(t), 4).

    The distances alone, each kind of pair in as few array operations as it allows (the
    same arithmetic, and so the same bits, as the kernels of :mod:`conebot.model.distance`
    that also return the closest points).
    """
    o = joint_origins(cell.arm, q)  # (m, 5, 3): links join consecutive origins; cone at 4
    g = cell.geometry
    cone = o[:, 4]
    out = np.empty((len(t), len(pairs)))
    radius = np.array([*g.link_radius, g.cone_radius])
    floor = [j for j, p in enumerate(pairs) if p.kind == "floor"]
    if floor:
        if g.floor is None:
            p = pairs[floor[0]]
            raise InputError(f"pair {p.shape} ↔ floor, but cell '{cell.name}' has no floor")
        # the height of every origin above the plane; a capsule's lowest point is an end's
        height = np.einsum("...i,...i->...", o, g.floor.normal) - g.floor.offset
        i = np.array([SHAPES.index(pairs[j].shape) for j in floor])
        end = np.minimum(i + 1, 4)  # the cone: origin 4 alone
        out[:, floor] = np.minimum(height[:, np.minimum(i, 4)], height[:, end]) - radius[i]
    for k, sp in enumerate(spheres):
        cols = [j for j, p in enumerate(pairs) if p.kind == "sphere" and p.index == k]
        if not cols:
            continue
        c, alive = sp.position(t), sp.active(t)
        for j in cols:
            if pairs[j].shape == "cone":
                d = sphere_sphere(cone, g.cone_radius, c, sp.radius).distance
            else:
                i = SHAPES.index(pairs[j].shape)
                a, b = _link_ends(o, i)
                d = capsule_sphere_distance(a, b, g.link_radius[i], c, sp.radius)
            out[:, j] = np.where(alive, d, FAR)
    for j, p in enumerate(pairs):
        if p.kind == "box":
            box = g.boxes[p.index]
            if p.shape == "cone":
                out[:, j] = point_box_distance(cone, box) - g.cone_radius
            else:
                i = SHAPES.index(p.shape)
                out[:, j] = capsule_box_distance(*_link_ends(o, i), g.link_radius[i], box)
        elif p.kind == "self":
            k = p.index
            a2, b2 = _link_ends(o, k)
            if p.shape == "cone":  # as capsule_sphere: the closest point on the link's axis
                u = segment_parameter(cone, a2, b2)
                diff = cone - (a2 + u[:, None] * (b2 - a2))
                r1, r2 = g.link_radius[k], g.cone_radius
            else:
                i = SHAPES.index(p.shape)
                c1, c2 = closest_segment_segment(*_link_ends(o, i), a2, b2)
                diff = c2 - c1
                r1, r2 = g.link_radius[i], g.link_radius[k]
            out[:, j] = np.sqrt(np.einsum("...i,...i->...", diff, diff)) - r1 - r2
    return out


def bounded_distances(
    cell: Cell, pairs: Sequence[Pair], spheres: Sequence[MovingSphere], t: FloatArray,
    q: FloatArray, cutoff: float,
) -> tuple[FloatArray, np.ndarray]:  # fmt: skip
    """:func:`pair_distances`, except that a link–box distance known to exceed ``cutoff`` is
    replaced by its cheap lower bound: the distance from the box to the sphere around the
    capsule (centre its midpoint, radius half its length plus its own). Returns the distances
    and where they are such lower bounds (which keeps every certificate built on them valid).
    """
    boxed = [j for j, p in enumerate(pairs) if p.kind == "box" and p.shape != "cone"]
    rest = [j for j, p in enumerate(pairs) if p.kind != "box" or p.shape == "cone"]
    out = np.empty((len(t), len(pairs)))
    approx = np.zeros((len(t), len(pairs)), dtype=bool)
    if rest:  # every pair that is cheap anyway, in one pass
        out[:, rest] = pair_distances(cell, [pairs[j] for j in rest], spheres, t, q)
    if not boxed:
        return out, approx
    o = joint_origins(cell.arm, q)
    g = cell.geometry
    for k, box in enumerate(g.boxes):  # per box, every link's rows near it in one search
        cols = [j for j in boxed if pairs[j].index == k]
        if not cols:
            continue
        i = np.array([SHAPES.index(pairs[j].shape) for j in cols])
        a, b = o[:, i], o[:, i + 1]  # (m, links, 3)
        ab = b - a
        half = 0.5 * np.sqrt(np.einsum("...i,...i->...", ab, ab))
        mid = (0.5 * (a + b)).reshape(-1, 3)
        r = np.array(g.link_radius)[i]
        lb = point_box_distance(mid, box).reshape(half.shape) - half - r
        far = lb > cutoff
        out[:, cols], approx[:, cols] = lb, far
        rows, which = np.nonzero(~far)
        if rows.size:
            out[rows, np.array(cols)[which]] = capsule_box_distance(
                a[rows, which], b[rows, which], r[which], box
            )
    return out, approx


def static_clearances(cell: Cell, q: FloatArray) -> list[tuple[str, str, float]]:
    """(shape, fixture or link, signed distance [m]) for every static and self pair at q (4,)."""
    pairs = make_pairs(cell, ())
    d = pair_distances(cell, pairs, (), np.zeros(1), np.asarray(q, dtype=np.float64)[None, :])
    return [(p.shape, p.obstacle, float(d[0, j])) for j, p in enumerate(pairs)]
