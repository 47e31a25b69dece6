"""Continuous-time contact checking of a plan against moving spheres, boxes, the floor, itself.

**Method: sampling with a proven bound on the relative motion.** For a pair of rigid shapes
the signed distance d(t) changes no faster than the largest speed of any point of either
shape: |ḋ| ≤ L. Between two samples t_k, t_{k+1} = t_k + h this gives
``d(t) ≥ (d_k + d_{k+1} − L·h) / 2``. The plan is sampled every ``BASE_STEP_S``; every interval
whose bound is not positive is bisected (vectorised over all such intervals) until it is
either certified free or a sample with d ≤ 0 is found, down to ``TIME_RESOLUTION_S``. So no
contact between samples can be missed; contacts shallower than L·TIME_RESOLUTION_S/2
(micrometres) may be reported as touching or not.

The speed bound L for the arm comes from the plan itself: on each move every joint's peak
speed is |Δq_j| times the law's peak ṡ, and a point of the arm moves no faster than
Σ_j |q̇_j|·ℓ_j, with ℓ_j the arm's reach from joint j. An obstacle's speed is its track's
largest segment speed.

Shapes: links 1..4 are capsules between consecutive frame origins; the cone is a sphere at the
TCP. Pairs: every shape against every moving sphere and box; links 2–4 and the cone against
the floor (link 1 stands on it); self-collision of link 4 and the cone against link 1 (the
base column); adjacent links are never paired.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.distance import (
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
from conebot.model.shapes import MovingSphere, link_capsules
from conebot.planning.cell import Cell
from conebot.planning.plan import Plan

SHAPES = ("link1", "link2", "link3", "link4", "cone")
SELF_PAIRS = (("link4", "link1"), ("cone", "link1"))
BASE_STEP_S = 0.01
BROAD_MARGIN_M = 0.1
"""Link–box distances above the largest required one + this are only bounded from below."""
TIME_RESOLUTION_S = 1e-6
FAR = 1e9
"""Distance reported for an obstacle that does not exist at that time [m]."""


@dataclass(frozen=True, slots=True)
class Pair:
    """A checked pair: a robot shape and an obstacle (sphere, box, floor or a link)."""

    shape: str
    obstacle: str
    kind: str  # "sphere", "box", "floor", "self"
    index: int  # index into the obstacle list of that kind (or of SHAPES for self)


@dataclass(frozen=True, slots=True)
class Contact:
    """A time interval in contact.

    Attributes:
        start_s: First instant in contact [s] (to TIME_RESOLUTION_S).
        end_s: Last instant in contact [s].
        link: Robot shape.
        obstacle: Obstacle name.
        min_distance_m: Deepest signed distance in the interval [m] (≤ 0).
    """

    start_s: float
    end_s: float
    link: str
    obstacle: str
    min_distance_m: float


@dataclass(frozen=True, slots=True)
class ContactReport:
    """Result of :func:`check_collisions`.

    Attributes:
        collision_free: No pair closer than it must keep (0, or the ``clearance`` given) at
            any instant.
        first_contact: The earliest contact, or None.
        min_distance_m: Smallest signed distance over all pairs and times [m].
        min_distance_t_s: When it occurs [s].
        min_distance_pair: (shape, obstacle) of the minimum.
        intervals: Every interval closer than allowed (in contact, or inside the clearance),
            sorted by start; each with its smallest distance.
        evaluations: Pair-distance evaluations used (the cost of the proof).
    """

    collision_free: bool
    first_contact: Contact | None
    min_distance_m: float
    min_distance_t_s: float
    min_distance_pair: tuple[str, str]
    intervals: tuple[Contact, ...]
    evaluations: int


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
    cell: Cell, pairs: Sequence[Pair], spheres: Sequence[MovingSphere], t: FloatArray,
    q: FloatArray,
) -> FloatArray:  # fmt: skip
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


def _broad_phase(
    cell: Cell, pairs: Sequence[Pair], spheres: Sequence[MovingSphere], t: FloatArray,
    q: FloatArray, cutoff: float,
) -> tuple[FloatArray, np.ndarray]:  # fmt: skip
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


def robot_speed_bound(cell: Cell, plan: Plan) -> tuple[FloatArray, FloatArray]:
    """Segment start times and a bound on the speed of any point of the arm on each [m/s]."""
    arm = cell.arm
    r = max(cell.geometry.link_radius + (cell.geometry.cone_radius,))
    reach = arm.a2 + arm.a3 + arm.a4 + r  # from joint 2 (and radially from the base axis)
    lever = np.array([reach, reach, arm.a3 + arm.a4 + r, arm.a4 + r])
    starts, bounds = [], []
    for seg in plan.segments:
        starts.append(seg.start_s)
        if seg.move is None:
            bounds.append(0.0)
            continue
        sdot = seg.move.profile.peak_speed()
        qdot = np.abs(seg.move.delta) * sdot
        bounds.append(float(qdot @ lever))
    return np.array(starts), np.array(bounds)


@dataclass(frozen=True, slots=True)
class Clearance:
    """Distances each pair must keep, instead of 0 (contact).

    Attributes:
        fixtures_m: What every link and the cone must keep from every box and the floor [m].
        relaxed: ``(t0, t1, fixture, distance_m)``: between t0 and t1 (open interval) the pairs
            with that fixture need only ``distance_m`` (a station's allowance).
    """

    fixtures_m: float
    relaxed: tuple[tuple[float, float, str, float], ...] = ()

    def at(self, fixture: str, t: float) -> float:
        """What a shape must keep from this fixture at time t [m]."""
        for t0, t1, name, value in self.relaxed:
            if name == fixture and t0 < t < t1:
                return value
        return self.fixtures_m


def _need(pairs: Sequence[Pair], clearance: Clearance | None) -> Callable[..., FloatArray]:
    """need(t (m,), cols (m,) or (n,)) → the distance each (time, pair) must keep [m]."""
    fixture = np.array([p.kind in ("box", "floor") for p in pairs])
    base = np.where(fixture, clearance.fixtures_m if clearance else 0.0, 0.0)
    names = np.array([p.obstacle for p in pairs])
    relaxed = clearance.relaxed if clearance else ()

    def need(t: FloatArray, cols: np.ndarray) -> FloatArray:
        out: FloatArray = np.array(base[cols], dtype=np.float64)
        for t0, t1, name, value in relaxed:
            hit = (names[cols] == name) & fixture[cols] & (t > t0) & (t < t1)
            out = np.where(hit, value, out)
        return out

    return need


def check_collisions(
    plan: Plan, cell: Cell, obstacles: Sequence[MovingSphere] = (),
    clearance: Clearance | None = None,
) -> ContactReport:  # fmt: skip
    """Continuous-time contact check of a plan (see the module docstring for the proof).

    Args:
        plan: The plan.
        cell: Its cell (arm, geometry).
        obstacles: Moving spheres (people).
        clearance: Distances the pairs must keep (default: 0, i.e. contact); an interval is
            reported wherever a pair comes closer than that.

    Example:
        >>> from conebot.config import default_cell
        >>> from conebot.planning import plan_order
        >>> cell = default_cell()
        >>> check_collisions(plan_order(["mango"], cell), cell).collision_free
        True
    """
    T = plan.cycle_time_s
    pairs = make_pairs(cell, obstacles)
    seg_t, seg_v = robot_speed_bound(cell, plan)
    obs_v = np.array([
        obstacles[p.index].max_speed if p.kind == "sphere" else 0.0 for p in pairs
    ])  # fmt: skip
    if obstacles:  # people move during dwells too
        knots = [np.linspace(0.0, T, max(int(np.ceil(T / BASE_STEP_S)), 1) + 1), seg_t]
    else:  # only the arm moves: a dwell (speed bound 0) is certified by its two ends
        knots = [np.array([0.0, T]), seg_t]
        for seg in plan.segments:
            if seg.move is not None and seg.duration_s > 0:
                n = max(int(np.ceil(seg.duration_s / BASE_STEP_S)), 1)
                knots.append(np.linspace(seg.start_s, seg.start_s + seg.duration_s, n + 1))
    for sp in obstacles:
        knots.append(np.clip(sp.times, 0.0, T))
    if clearance is not None:  # no interval straddles a change of the required distance
        knots += [np.clip([r[0], r[1]], 0.0, T) for r in clearance.relaxed]
    t = np.unique(np.concatenate(knots))
    q = plan.evaluate(t)[0]
    need = _need(pairs, clearance)
    cols_all = np.arange(len(pairs))
    needed = need(t[:, None], cols_all[None, :])
    D, approx = _broad_phase(cell, pairs, obstacles, t, q, float(np.max(needed)) + BROAD_MARGIN_M)
    E = D - needed  # < 0: closer than allowed
    evaluations = D.size

    def lipschitz(t0: FloatArray, t1: FloatArray, cols: np.ndarray) -> FloatArray:
        # the robot bound over [t0, t1]: max over the plan segments it overlaps
        i0 = np.clip(np.searchsorted(seg_t, t0, side="right") - 1, 0, len(seg_t) - 1)
        i1 = np.clip(np.searchsorted(seg_t, t1, side="left") - 1, 0, len(seg_t) - 1)
        rob = np.maximum(seg_v[i0], seg_v[i1])
        if len(seg_t) > 1:  # an interval spanning more than two segments: take the max between
            cm = np.maximum.accumulate(seg_v)  # cheap upper bound when i1 > i0 + 1
            rob = np.where(i1 > i0 + 1, cm[i1], rob)
        self_pair = np.array([p.kind == "self" for p in pairs])[cols]
        out: FloatArray = np.where(self_pair, 2 * rob, rob) + obs_v[cols]
        return out

    # intervals (k, j) not certified by the bound
    # (t has at least the two ends of the cycle)
    width = np.diff(t)[:, None]
    L0 = lipschitz(t[:-1, None], t[1:, None], np.arange(len(pairs)))
    k_idx, j_idx = np.nonzero((E[:-1] + E[1:]) / 2 - L0 * width / 2 <= 0)
    lo_t, hi_t = t[k_idx], t[k_idx + 1]
    lo_d, hi_d = E[k_idx, j_idx], E[k_idx + 1, j_idx]
    samples: list[tuple[FloatArray, np.ndarray, FloatArray, FloatArray]] = []  # t, pair, d, e
    while lo_t.size:
        mid = 0.5 * (lo_t + hi_t)
        qm = plan.evaluate(mid)[0]
        dm = np.empty(mid.size)
        for j in np.unique(j_idx):  # each interval needs only its own pair
            sel = j_idx == j
            dm[sel] = pair_distances(cell, [pairs[j]], obstacles, mid[sel], qm[sel])[:, 0]
        evaluations += mid.size
        em = dm - need(mid, j_idx)
        samples.append((mid, j_idx, dm, em))
        dm = em
        nl_t = np.concatenate([lo_t, mid])
        nh_t = np.concatenate([mid, hi_t])
        nl_d = np.concatenate([lo_d, dm])
        nh_d = np.concatenate([dm, hi_d])
        nj = np.concatenate([j_idx, j_idx])
        h = nh_t - nl_t
        bound = (nl_d + nh_d) / 2 - lipschitz(nl_t, nh_t, nj) * h / 2
        # keep what is neither certified free nor already known in contact at both ends,
        # nor resolved to the time resolution (except across a sign change)
        in_contact = (nl_d <= 0) & (nh_d <= 0)
        change = (nl_d > 0) != (nh_d > 0)
        keep = (bound <= 0) & ~in_contact & (h > TIME_RESOLUTION_S)
        keep |= change & (h > TIME_RESOLUTION_S)
        lo_t, hi_t, lo_d, hi_d, j_idx = nl_t[keep], nh_t[keep], nl_d[keep], nh_d[keep], nj[keep]
    # all samples per pair, time-sorted
    extra_t = np.concatenate([s[0] for s in samples]) if samples else np.array([])
    extra_j = np.concatenate([s[1] for s in samples]) if samples else np.array([], int)
    extra_d = np.concatenate([s[2] for s in samples]) if samples else np.array([])
    extra_e = np.concatenate([s[3] for s in samples]) if samples else np.array([])
    intervals: list[Contact] = []
    # the reported minimum must be exact: while the closest pair's minimum rests on broad-phase
    # lower bounds, compute that pair exactly (each pass makes one more pair exact)
    while True:
        col_min = np.min(D, axis=0)
        j_best = int(np.argmin(col_min)) if len(pairs) else 0
        if not len(pairs) or not np.any(approx[:, j_best]):
            break
        D[:, j_best] = pair_distances(cell, [pairs[j_best]], obstacles, t, q)[:, 0]
        evaluations += len(t)
        approx[:, j_best] = False
    E = D - needed
    best = (np.inf, 0.0, ("", ""))
    for j, p in enumerate(pairs):
        sel = extra_j == j
        tj = np.concatenate([t, extra_t[sel]])
        dj = np.concatenate([D[:, j], extra_d[sel]])
        ej = np.concatenate([E[:, j], extra_e[sel]])
        order = np.argsort(tj, kind="stable")
        tj, dj, ej = tj[order], dj[order], ej[order]
        m = int(np.argmin(dj))
        if dj[m] < best[0]:
            best = (float(dj[m]), float(tj[m]), (p.shape, p.obstacle))
        inside = ej <= 0
        if not np.any(inside):
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], inside.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            intervals.append(
                Contact(float(tj[a]), float(tj[b - 1]), p.shape, p.obstacle, float(np.min(dj[a:b])))
            )
    intervals.sort(key=lambda c: (c.start_s, c.link, c.obstacle))
    return ContactReport(
        collision_free=not intervals,
        first_contact=intervals[0] if intervals else None,
        min_distance_m=best[0],
        min_distance_t_s=best[1],
        min_distance_pair=best[2],
        intervals=tuple(intervals),
        evaluations=evaluations,
    )
