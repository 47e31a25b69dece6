"""The pairs a contact check measures, and their signed distances at given configurations.

Shapes: links 1..4 are capsules between consecutive frame origins; the cone is a sphere at the
TCP. Pairs: every shape against every moving sphere and box; links 2–4 and the cone against
the floor (link 1 stands on it); self-collision of link 4 and the cone against link 1 (the
base column); adjacent links are never paired. :mod:`conebot.collision.contacts` turns these
distances into a continuous-time check.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.cell import Cell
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


def _heights(cell: Cell, o: FloatArray) -> FloatArray:
    """Height of every frame origin (m, 5) above the floor plane [m]."""
    plane = cell.geometry.floor
    if plane is None:
        raise InputError(f"a pair with the floor, but cell '{cell.name}' has no floor")
    out: FloatArray = np.einsum("...i,...i->...", o, plane.normal) - plane.offset
    return out


def _column(
    cell: Cell, p: Pair, spheres: Sequence[MovingSphere], t: FloatArray, o: FloatArray
) -> FloatArray:
    """The distances of one pair at rows with frame origins o (m, 5, 3), (m,) [m]."""
    g = cell.geometry
    cone = o[:, 4]
    i = SHAPES.index(p.shape)
    r = g.cone_radius if p.shape == "cone" else g.link_radius[i]
    if p.kind == "floor":  # a capsule's lowest point is one of its ends
        h = _heights(cell, o)
        d: FloatArray = np.minimum(h[:, min(i, 4)], h[:, min(i + 1, 4)]) - r
    elif p.kind == "sphere":
        sp = spheres[p.index]
        c = sp.position(t)
        d = (
            sphere_sphere(cone, r, c, sp.radius).distance
            if p.shape == "cone"
            else capsule_sphere_distance(o[:, i], o[:, i + 1], r, c, sp.radius)
        )
        d = np.where(sp.active(t), d, FAR)
    elif p.kind == "box":
        box = g.boxes[p.index]
        d = (
            point_box_distance(cone, box) - r
            if p.shape == "cone"
            else capsule_box_distance(o[:, i], o[:, i + 1], r, box)
        )
    else:
        k = p.index
        a2, b2 = o[:, k], o[:, k + 1]
        if p.shape == "cone":  # as capsule_sphere: the closest point on the link's axis
            u = segment_parameter(cone, a2, b2)
            diff = cone - (a2 + u[:, None] * (b2 - a2))
            r1, r2 = g.link_radius[k], r
        else:
            c1, c2 = closest_segment_segment(o[:, i], o[:, i + 1], a2, b2)
            diff = c2 - c1
            r1, r2 = r, g.link_radius[k]
        d = np.sqrt(np.einsum("...i,...i->...", diff, diff)) - r1 - r2
    return d


def pair_distances(
    cell: Cell,
    pairs: Sequence[Pair],
    spheres: Sequence[MovingSphere],
    t: FloatArray,
    q: FloatArray,
) -> FloatArray:
    """Signed distances (len(t), len(pairs)) at times t with configurations q (len(t), 4).

    The distances alone, each kind of pair in as few array operations as it allows (the
    same arithmetic, and so the same bits, as the kernels of :mod:`conebot.model.distance`
    that also return the closest points).
    """
    return _distances(cell, pairs, spheres, t, joint_origins(cell.arm, q))


def _distances(
    cell: Cell, pairs: Sequence[Pair], spheres: Sequence[MovingSphere], t: FloatArray, o: FloatArray
) -> FloatArray:
    """:func:`pair_distances` from the frame origins o (m, 5, 3) (links join consecutive
    origins; the cone is at origin 4)."""
    out = np.empty((len(t), len(pairs)))
    floor = [j for j, p in enumerate(pairs) if p.kind == "floor"]
    if floor:  # every floor pair at once
        h = _heights(cell, o)
        i = np.array([SHAPES.index(pairs[j].shape) for j in floor])
        radius = np.array([*cell.geometry.link_radius, cell.geometry.cone_radius])
        out[:, floor] = np.minimum(h[:, np.minimum(i, 4)], h[:, np.minimum(i + 1, 4)]) - radius[i]
    for j, p in enumerate(pairs):
        if p.kind != "floor":
            out[:, j] = _column(cell, p, spheres, t, o)
    return out


def pair_distances_at(
    cell: Cell,
    pairs: Sequence[Pair],
    spheres: Sequence[MovingSphere],
    t: FloatArray,
    q: FloatArray,
    cols: np.ndarray,
) -> FloatArray:
    """The distance of pair ``cols[m]`` at time ``t[m]``, configuration ``q[m]``, (m,) [m].

    One kinematics pass for all rows; every link–box row in one search.
    """
    o = joint_origins(cell.arm, q)
    out = np.empty(len(t))
    todo = np.ones(len(t), dtype=bool)
    g = cell.geometry
    link_box = np.array([p.kind == "box" and p.shape != "cone" for p in pairs], dtype=bool)
    rows = np.flatnonzero(link_box[cols]) if len(pairs) else np.zeros(0, int)
    if rows.size:  # every box's rows in one search
        i = np.array([SHAPES.index(p.shape) for p in pairs])[cols[rows]]
        box_of = np.array([p.index for p in pairs])[cols[rows]]
        r = np.array(g.link_radius)[i]
        out[rows] = capsule_box_distance(o[rows, i], o[rows, i + 1], r, list(g.boxes), box_of)
        todo[rows] = False
    for j in np.unique(cols[todo]):
        sel = np.flatnonzero(todo & (cols == j))
        out[sel] = _column(cell, pairs[j], spheres, t[sel], o[sel])
    return out


def bounded_distances(
    cell: Cell,
    pairs: Sequence[Pair],
    spheres: Sequence[MovingSphere],
    t: FloatArray,
    q: FloatArray,
    cutoff: float,
    wanted: np.ndarray | None = None,
) -> tuple[FloatArray, np.ndarray, np.ndarray]:
    """:func:`pair_distances`, except that a link–box distance known to exceed ``cutoff`` is
    replaced by its cheap lower bound: the distance from the box to the sphere around the
    capsule (centre its midpoint, radius half its length plus its own).

    Args:
        cell: The cell.
        pairs: The pairs (P of them).
        spheres: The moving spheres the pairs index.
        t: Times (m,) [s].
        q: Configurations (m, 4) [rad].
        cutoff: Link–box distances above it may be bounds [m].
        wanted: (m, P): the entries needed (default: all); self, sphere and link–box entries
            not wanted are left out (unless known far: a link–box bound is cheap), the floor
            and cone–box pairs, cheap, are computed for every row.

    Returns:
        ``(distances, bound, valid)``, each (m, P): the distances [m], where they are such
        lower bounds (which keeps every certificate built on them valid), and where they are
        computed at all.
    """
    m = len(t)
    o = joint_origins(cell.arm, q)
    boxed = [j for j, p in enumerate(pairs) if p.kind == "box" and p.shape != "cone"]
    cheap = [
        j
        for j, p in enumerate(pairs)
        if p.kind == "floor" or (p.kind == "box" and p.shape == "cone")
    ]
    out = np.empty((m, len(pairs)))
    approx = np.zeros((m, len(pairs)), dtype=bool)
    valid = np.ones((m, len(pairs)), dtype=bool)
    if cheap:  # the floor and cone–box pairs: a few operations for every row
        out[:, cheap] = _distances(cell, [pairs[j] for j in cheap], spheres, t, o)
    for j, p in enumerate(pairs):  # self and sphere pairs: the rows wanted
        if p.kind in ("self", "sphere"):
            if wanted is None:
                out[:, j] = _column(cell, p, spheres, t, o)
                continue
            valid[:, j] = wanted[:, j]
            rows = np.flatnonzero(wanted[:, j])
            if rows.size:
                out[rows, j] = _column(cell, p, spheres, t[rows], o[rows])
    if not boxed:
        return out, approx, valid
    g = cell.geometry
    # the lower bound of every link–box entry; the near ones wanted, all boxes in one search
    pick = []
    for k, box in enumerate(g.boxes):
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
        near = ~far if wanted is None else ~far & wanted[:, cols]
        valid[:, cols] = far | near
        rows, which = np.nonzero(near)
        pick.append((rows, np.array(cols)[which], i[which], r[which], np.full(rows.size, k)))
    if pick:
        rows, at, links, radii, box_of = (np.concatenate(x) for x in zip(*pick, strict=True))
        if rows.size:
            out[rows, at] = capsule_box_distance(
                o[rows, links], o[rows, links + 1], radii, list(g.boxes), box_of
            )
    return out, approx, valid


def static_clearances(cell: Cell, q: FloatArray) -> list[tuple[str, str, float]]:
    """(shape, fixture or link, signed distance [m]) for every static and self pair at q (4,)."""
    pairs = make_pairs(cell, ())
    d = pair_distances(cell, pairs, (), np.zeros(1), np.asarray(q, dtype=np.float64)[None, :])
    return [(p.shape, p.obstacle, float(d[0, j])) for j, p in enumerate(pairs)]
