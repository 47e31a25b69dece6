# Frozen oracle: src/conebot/planning/contacts.py at d576d19, verbatim but for imports.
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

The shapes and pairs, and their distances, are in :mod:`conebot.planning.pairs` (re-exported
here).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.model.cell import Cell
from conebot.model.shapes import MovingSphere
from conebot.trajectory.plan import Plan
from tests.collision.frozen.pairs import (
    FAR,
    SELF_PAIRS,
    SHAPES,
    Pair,
    bounded_distances,
    make_pairs,
    pair_distances,
    static_clearances,
)

__all__ = [
    "FAR",
    "SELF_PAIRS",
    "SHAPES",
    "Clearance",
    "Contact",
    "ContactReport",
    "Pair",
    "check_collisions",
    "make_pairs",
    "pair_distances",
    "robot_speed_bound",
    "static_clearances",
]

BASE_STEP_S = 0.01
BROAD_MARGIN_M = 0.1
"""Link–box distances above the largest required one + this are only bounded from below."""
TIME_RESOLUTION_S = 1e-6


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
    plan: Plan,
    cell: Cell,
    obstacles: Sequence[MovingSphere] = (),
    clearance: Clearance | None = None,
) -> ContactReport:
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
    obs_v = np.array([obstacles[p.index].max_speed if p.kind == "sphere" else 0.0 for p in pairs])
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
    cutoff = float(np.max(needed)) + BROAD_MARGIN_M
    D, approx = bounded_distances(cell, pairs, obstacles, t, q, cutoff)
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
