# Frozen oracle: src/conebot/planning/pairs.py at d576d19, verbatim but for imports.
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
from conebot.model.cell import Cell
from conebot.model.shapes import MovingSphere, link_capsules
from tests.collision.frozen.distance import (
    capsule_box,
    capsule_capsule,
    capsule_plane,
    capsule_sphere,
    capsule_sphere_distance,
    point_box_distance,
    sphere_box,
    sphere_plane,
    sphere_sphere,
)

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


def pair_distances(
    cell: Cell,
    pairs: Sequence[Pair],
    spheres: Sequence[MovingSphere],
    t: FloatArray,
    q: FloatArray,
) -> FloatArray:
    """Signed distances (len(t), len(pairs)) at times t with configurations q (len(t), 4)."""
    seg, cone = link_capsules(cell.arm, q)
    g = cell.geometry
    out = np.empty((len(t), len(pairs)))
    for j, p in enumerate(pairs):
        is_cone = p.shape == "cone"
        if not is_cone:
            i = SHAPES.index(p.shape)
            a, b, r = seg[:, i, 0], seg[:, i, 1], g.link_radius[i]
        if p.kind == "sphere":
            sp = spheres[p.index]
            c = sp.position(t)
            d = (
                sphere_sphere(cone, g.cone_radius, c, sp.radius).distance
                if is_cone
                else capsule_sphere_distance(a, b, r, c, sp.radius)
            )
            d = np.where(sp.active(t), d, FAR)
        elif p.kind == "box":
            box = g.boxes[p.index]
            d = (
                sphere_box(cone, g.cone_radius, box) if is_cone else capsule_box(a, b, r, box)
            ).distance
        elif p.kind == "floor":
            if g.floor is None:
                raise InputError(f"pair {p.shape} ↔ floor, but cell '{cell.name}' has no floor")
            d = (
                sphere_plane(cone, g.cone_radius, g.floor)
                if is_cone
                else capsule_plane(a, b, r, g.floor)
            ).distance
        else:
            k = p.index
            a2, b2, r2 = seg[:, k, 0], seg[:, k, 1], g.link_radius[k]
            d = (
                capsule_sphere(a2, b2, r2, cone, g.cone_radius)
                if is_cone
                else capsule_capsule(a, b, r, a2, b2, r2)
            ).distance
        out[:, j] = d
    return out


def bounded_distances(
    cell: Cell,
    pairs: Sequence[Pair],
    spheres: Sequence[MovingSphere],
    t: FloatArray,
    q: FloatArray,
    cutoff: float,
) -> tuple[FloatArray, np.ndarray]:
    """:func:`pair_distances`, except that a link–box distance known to exceed ``cutoff`` is
    replaced by its cheap lower bound: the distance from the box to the sphere around the
    capsule (centre its midpoint, radius half its length plus its own). Returns the distances
    and where they are such lower bounds (which keeps every certificate built on them valid).
    """
    seg = link_capsules(cell.arm, q)[0]
    out = np.empty((len(t), len(pairs)))
    approx = np.zeros((len(t), len(pairs)), dtype=bool)
    rest = [j for j, p in enumerate(pairs) if p.kind != "box" or p.shape == "cone"]
    if rest:  # every pair that is cheap anyway, in one pass
        out[:, rest] = pair_distances(cell, [pairs[j] for j in rest], spheres, t, q)
    for j, p in enumerate(pairs):
        if p.kind != "box" or p.shape == "cone":
            continue
        i = SHAPES.index(p.shape)
        a, b = seg[:, i, 0], seg[:, i, 1]
        half = 0.5 * np.sqrt(np.einsum("ij,ij->i", b - a, b - a))
        box = cell.geometry.boxes[p.index]
        lb = point_box_distance(0.5 * (a + b), box) - half - cell.geometry.link_radius[i]
        far = lb > cutoff
        out[:, j] = lb
        approx[:, j] = far
        near = ~far
        if np.any(near):
            out[near, j] = pair_distances(cell, [p], spheres, t[near], q[near])[:, 0]
    return out, approx


def static_clearances(cell: Cell, q: FloatArray) -> list[tuple[str, str, float]]:
    """(shape, fixture or link, signed distance [m]) for every static and self pair at q (4,)."""
    pairs = make_pairs(cell, ())
    d = pair_distances(cell, pairs, (), np.zeros(1), np.asarray(q, dtype=np.float64)[None, :])
    return [(p.shape, p.obstacle, float(d[0, j])) for j, p in enumerate(pairs)]
