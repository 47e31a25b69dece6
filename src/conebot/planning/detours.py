"""Detours: a way around a fixture when a leg's straight move comes too close to it.

A deterministic, small search in the level-cone configuration space: candidate paths of one or
two vias — **lifts** (up from the start, across, down to the goal: ``LIFTS_M`` above each end,
and above the straight path's TCP midpoint) and single vias on a joint-space **lattice** about
the midpoint (``DETOUR_STEPS_RAD``) — ranked by joint-space length, screened cheaply (links as
sphere chains, ``SCREEN_SAMPLES`` instants); up to ``DETOUR_BUDGET`` get the exact
continuous-time check with the cell's clearance and the fastest that passes wins. Vias keep
the joint limits and every move the singularity margin; the arm rests at each via (no
blending yet). See docs/planning.md, "Fixtures: clearance, reroutes and detours".
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.clearance import Clearance
from conebot.collision.contacts import check_collisions
from conebot.errors import ConebotError
from conebot.ik.closed_form import ik
from conebot.model.cell import Cell
from conebot.model.distance import point_box_distance
from conebot.model.kinematics import level_configuration, tcp_position
from conebot.model.shapes import link_capsules
from conebot.planning.legs import Leg, cone_duration_bounds, straight_leg
from conebot.trajectory import Law, Move, plan_move
from conebot.trajectory.plan import Plan, Segment

DETOUR_STEPS_RAD = (-0.8, -0.4, 0.0, 0.4, 0.8)
"""Offsets of the detour lattice around the midpoint, per joint q1, q2, q3 [rad]."""
LIFTS_M = (0.06, 0.12, 0.2, 0.3)
"""Heights [m] above the start, goal and midpoint at which lift vias are tried."""
DETOUR_BUDGET = 16
"""Candidate paths given the exact check (shortest first) before a leg is given up."""
SCREEN_SAMPLES = 48
SCREEN_MARGIN_M = 0.01
"""A candidate whose samples come within clearance + this of a fixture is not checked
further (the spheres stand inside the capsules, so this only rejects near misses)."""


def clear(cell: Cell, moves: tuple[Move, ...]) -> bool:
    """Whether rest-to-rest moves keep the cell's clearance (continuous-time check), after a
    cheap screen on SCREEN_SAMPLES instants per move that rejects near misses early."""
    return screened(cell, moves) and exactly_clear(cell, moves)


def screened(cell: Cell, moves: tuple[Move, ...]) -> bool:
    """The cheap screen: no sampled sphere of links 2–4 or the cone within the clearance +
    SCREEN_MARGIN_M of a fixture (necessary for :func:`exactly_clear`, not sufficient)."""
    g = cell.geometry
    f = np.linspace(0.0, 1.0, 5)
    radii = np.array([*np.repeat(g.link_radius[1:], len(f)), g.cone_radius])
    for mv in moves:
        s = np.linspace(0.0, mv.duration, SCREEN_SAMPLES)
        seg, cone = link_capsules(cell.arm, mv.evaluate(s)[0])
        # links 2–4 as chains of spheres, and the cone: an upper bound on their distances
        a, b = seg[:, 1:, 0], seg[:, 1:, 1]
        pts = a[:, :, None, :] + f[None, None, :, None] * (b - a)[:, :, None, :]
        pts = np.concatenate([pts.reshape(len(seg), -1, 3), cone[:, None, :]], axis=1)
        near = [float(np.min(point_box_distance(pts, box) - radii)) for box in g.boxes]
        if g.floor is not None:
            near.append(float((pts[..., 2] - radii).min() - g.floor.offset))
        if near and min(near) < cell.clearance_m + SCREEN_MARGIN_M:
            return False
    return True


def exactly_clear(cell: Cell, moves: tuple[Move, ...]) -> bool:
    """The exact continuous-time contact check of the moves against the cell's clearance."""
    segs, t = [], 0.0
    for mv in moves:
        segs.append(Segment("move", t, mv.duration, "a", "b", "detour", mv.q_from, mv.q_to, mv))
        t += mv.duration
    plan = Plan((), cell.name, moves[0].law, tuple(segs), (), t, 0.0, ())
    return check_collisions(plan, cell, (), Clearance(cell.clearance_m)).collision_free


def _lifted(cell: Cell, q: FloatArray, dz: float) -> FloatArray | None:
    """The level configuration with the TCP dz above q's, on the IK branch nearest q (its
    angles unwrapped next to q's), or None if unreachable or outside the limits."""
    p = tcp_position(cell.arm, q) + np.array([0.0, 0.0, dz])
    try:
        sols = ik(cell.arm, p, q_ref=q)
    except ConebotError:
        return None
    for sol in sols:
        qv = q + (np.asarray(sol.q) - q + math.pi) % (2 * math.pi) - math.pi
        if cell.arm.limits.within(qv):
            return qv
    return None


def _candidates(cell: Cell, qa: FloatArray, qb: FloatArray) -> list[tuple[FloatArray, ...]]:
    """Via chains, shortest joint-space path first."""
    arm = cell.arm
    chains: list[tuple[FloatArray, ...]] = []
    mid = 0.5 * (qa + qb)
    for dz in LIFTS_M:
        up_a, up_b, up_m = _lifted(cell, qa, dz), _lifted(cell, qb, dz), _lifted(cell, mid, dz)
        if up_a is not None and up_b is not None:
            chains.append((up_a, up_b))
        for v in (up_m, up_a, up_b):
            if v is not None:
                chains.append((v,))
    for d in itertools.product(DETOUR_STEPS_RAD, repeat=3):
        if any(d):
            qv = level_configuration(arm, mid[:3] + np.array(d))
            if arm.limits.within(qv):
                chains.append((qv,))

    def length(ch: tuple[FloatArray, ...]) -> float:
        pts = (qa, *ch, qb)
        return float(sum(np.abs(pts[i + 1] - pts[i]).sum() for i in range(len(pts) - 1)))

    chains.sort(key=length)
    return chains


def detour_leg(cell: Cell, qa: FloatArray, qb: FloatArray, law: Law) -> Leg | str:
    """The fastest path from qa to qb through one or two vias (see the module docstring)
    that keeps the clearance and the singularity margin; else a reason."""
    cands = _candidates(cell, qa, qb)
    # every candidate's moves at the joints' law, and a lower bound on its timed duration
    # (see cone_duration_bounds), in one batch: cheap, and they discard most candidates
    raws = [
        tuple(plan_move(pts[i], pts[i + 1], cell.arm.limits, law) for i in range(len(pts) - 1))
        for pts in ((qa, *ch, qb) for ch in cands)
    ]
    flat = cone_duration_bounds(cell, [mv for raw in raws for mv in raw])
    lower, k = [], 0
    for raw in raws:
        lower.append(max(sum(mv.duration for mv in raw), sum(flat[k : k + len(raw)])))
        k += len(raw)
    best: Leg | None = None
    tried = 0
    for chain, raw, low in zip(cands, raws, lower, strict=True):
        if tried >= DETOUR_BUDGET:
            break
        pts = (qa, *chain, qb)
        if best is not None and low >= best.duration:
            continue  # it cannot beat the best (skipped before any costly work)
        if not screened(cell, raw):
            continue
        legs = [straight_leg(cell, pts[i], pts[i + 1], law) for i in range(len(pts) - 1)]
        if not all(isinstance(lg, Leg) for lg in legs):
            continue
        ok = [lg for lg in legs if isinstance(lg, Leg)]
        duration = sum(lg.duration for lg in ok)
        if best is not None and duration >= best.duration:
            continue
        moves = tuple(mv for lg in ok for mv in lg.moves)
        tried += 1
        if exactly_clear(cell, moves):
            best = Leg(moves, duration, sum(lg.slowdown for lg in ok), "detour")
    if best is None:
        return (
            f"no detour through {len(cands)} candidate via paths ({tried} checked "
            f"exactly) keeps the clearance"
        )
    return best
