"""The continuous-time contact check of a plan against moving spheres, boxes, the floor, itself.

Sampling with a proven bound on the relative motion: a pair's signed distance changes no faster
than L (:mod:`~conebot.collision.speeds`), so between two samples h apart it is at least
(d_k + d_{k+1} − L·h) / 2. The plan is sampled every ``BASE_STEP_S``; every interval whose
bound is not positive is bisected until it is certified free or a sample in contact is found,
down to ``TIME_RESOLUTION_S``: no contact between samples can be missed. The screen
(:mod:`~conebot.collision.screen`) gives the same report for a fraction of the evaluations.
The method and its proof are written out in the guide (``docs/collision.md``, "The continuous
check").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.clearance import Clearance, need_of
from conebot.collision.discontinuities import jump_travel
from conebot.collision.pairs import make_pairs, pair_distances, pair_distances_at
from conebot.collision.screen import SCREEN_STRIDE, GridSamples, screen
from conebot.collision.speeds import (
    interval_bound,
    joint_speed_bounds,
    pair_speed_bounds,
    robot_speed_bound,
)
from conebot.model.cell import Cell
from conebot.model.shapes import MovingSphere
from conebot.trajectory.plan import Plan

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


def check_collisions(
    plan: Plan,
    cell: Cell,
    obstacles: Sequence[MovingSphere] = (),
    clearance: Clearance | None = None,
) -> ContactReport:
    """Continuous-time contact check of a plan (see the module docstring for the method).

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
    joint_speeds = joint_speed_bounds(plan)
    seg_t, seg_v = robot_speed_bound(cell, plan, joint_speeds)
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
    t_grid = np.unique(np.concatenate(knots))
    need = need_of(pairs, clearance)
    cols_all = np.arange(len(pairs))
    needed_grid = np.broadcast_to(
        need(t_grid[:, None], cols_all[None, :]), (len(t_grid), len(pairs))
    )
    cutoff = float(np.max(needed_grid)) + BROAD_MARGIN_M
    self_pair = np.array([p.kind == "self" for p in pairs], dtype=bool)
    pair_v = np.where(self_pair, 2 * seg_v[:, None], seg_v[:, None]) + obs_v  # (segments, P)
    lipschitz = interval_bound(seg_t, pair_v)
    tight = pair_speed_bounds(cell, plan, pairs, joint_speeds) + obs_v  # for the screen only
    # a sphere appears and vanishes at its first and last waypoint: brackets end there
    ends = np.clip([x for sp in obstacles for x in (sp.t_first, sp.t_last)], 0.0, T)
    grid = GridSamples(plan, cell, pairs, obstacles, t_grid, cutoff)
    n = len(t_grid)
    coarse = np.arange(0, n + SCREEN_STRIDE - 1, SCREEN_STRIDE)
    coarse[-1] = n - 1  # the last bracket may be shorter
    if len(ends):
        coarse = np.unique(np.concatenate([coarse, np.searchsorted(t_grid, ends)]))
    lo, steps = coarse[:-1], np.diff(t_grid)
    # every segment start is a knot, so a grid interval lies in one segment, and its bound is
    # that segment's (the value lipschitz() gives)
    seg_of = np.maximum(np.searchsorted(seg_t, t_grid[:-1], side="right") - 1, 0)
    plain = np.array_equal(seg_of, np.maximum(np.searchsorted(seg_t, t_grid[1:], "left") - 1, 0))
    ask = travel = np.full((len(lo), len(pairs)), np.inf)  # (otherwise: no screen)
    if plain and len(lo):
        # what the certificate asks of each grid interval (≤ c·v_k·h_k + v_obstacle·h_k, c = 2
        # for self pairs): a dwell (v = 0) asks nothing
        c = np.where(self_pair, 2.0, 1.0)
        ask = (
            np.maximum.reduceat(seg_v[seg_of] * steps, lo)[:, None] * c
            + np.maximum.reduceat(steps, lo)[:, None] * obs_v
        )
        # how far each distance can move over a bracket: its time in each segment times that
        # segment's tighter (as true) bound, plus any jump of q in it (a hand-built plan)
        by = np.searchsorted(lo, np.arange(n - 1), side="right") - 1
        H = np.bincount(by * len(seg_t) + seg_of, steps, len(lo) * len(seg_t)).reshape(len(lo), -1)
        travel = H @ tight + jump_travel(cell, plan, pairs, t_grid[coarse])
    evaluations = screen(
        grid, needed_grid, coarse, ask, travel, bool(clearance and clearance.relaxed)
    )
    rows = np.flatnonzero(grid.have_row)  # from here on, the evaluated samples only
    t, q, D, approx = t_grid[rows], grid.q[rows], grid.D[rows], grid.approx[rows]
    needed, have = needed_grid[rows], grid.have[rows]
    E = D - needed  # < 0: closer than allowed

    # intervals (k, j) not certified by the bound: grid intervals with both ends evaluated
    # (any other is certified by the screen)
    adj = np.flatnonzero(rows[1:] == rows[:-1] + 1)
    width = (t[adj + 1] - t[adj])[:, None]
    L0 = pair_v[seg_of[rows[adj]]] if plain else lipschitz(t[adj], t[adj + 1], None)
    open_ = ((E[adj] + E[adj + 1]) / 2 - L0 * width / 2 <= 0) & have[adj] & have[adj + 1]
    kk, j_idx = np.nonzero(open_)
    k_idx = adj[kk]
    lo_t, hi_t = t[k_idx], t[k_idx + 1]
    lo_d, hi_d = E[k_idx, j_idx], E[k_idx + 1, j_idx]
    samples: list[tuple[FloatArray, np.ndarray, FloatArray, FloatArray]] = []  # t, pair, d, e
    while lo_t.size:
        mid = 0.5 * (lo_t + hi_t)
        qm = plan.positions(mid)
        dm = pair_distances_at(cell, pairs, obstacles, mid, qm, j_idx)  # each its own pair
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
    while len(pairs):
        j_best = int(np.argmin(np.min(np.where(have, D, np.inf), axis=0)))
        sel = np.flatnonzero(have[:, j_best] & approx[:, j_best])
        if not sel.size:
            break
        D[sel, j_best] = pair_distances(cell, [pairs[j_best]], obstacles, t[sel], q[sel])[:, 0]
        evaluations += len(sel)
        approx[:, j_best] = False
    E = D - needed
    best = (np.inf, 0.0, ("", ""))
    order_j = np.argsort(extra_j, kind="stable")
    cuts = np.searchsorted(extra_j[order_j], np.arange(len(pairs) + 1))
    # a pair without extra samples or any inside needs no loop: its grid minimum, at once
    Dm = np.where(have, D, np.inf)
    first = np.argmin(Dm, axis=0) if len(t) else np.zeros(len(pairs), int)
    simple = (cuts[1:] == cuts[:-1]) & ~np.any(have & (E <= 0), axis=0)
    for j, p in enumerate(pairs):
        if simple[j]:
            if Dm[first[j], j] < best[0]:
                best = (float(Dm[first[j], j]), float(t[first[j]]), (p.shape, p.obstacle))
            continue
        sel = order_j[cuts[j] : cuts[j + 1]]
        rows_j = have[:, j]
        if not sel.size:  # the evaluated grid alone, time-sorted already
            tj, dj, ej = t[rows_j], D[rows_j, j], E[rows_j, j]
        else:
            tj = np.concatenate([t[rows_j], extra_t[sel]])
            dj = np.concatenate([D[rows_j, j], extra_d[sel]])
            ej = np.concatenate([E[rows_j, j], extra_e[sel]])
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
