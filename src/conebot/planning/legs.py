"""Legs: the ways from one configuration to the next — straight, via, or around a fixture.

* **Straight.** A synchronized straight move in joint space (:mod:`conebot.trajectory.move`),
  the cone level exactly, minimum-time for the law; slowed uniformly where the cell bounds the
  cone's acceleration (``k = √(a_peak / a_cone)``).
* **Via (singularities).** A straight move closer than the cell's margin to a singular set is
  replaced by two through a via configuration (the elbow bent the other way, on a grid).
* **Detour (fixtures).** A straight move that comes closer than the cell's clearance to a
  fixture is replaced by two through the via configuration, from a deterministic lattice
  around the midpoint (shortest joint-space detours first), whose two moves keep the
  clearance in the continuous-time check. The arm comes to rest at the via (rest-to-rest
  moves); blending through vias is future work.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.model.distance import sphere_box
from conebot.model.kinematics import level_configuration, tcp_velocity_acceleration
from conebot.model.shapes import link_capsules
from conebot.model.singularity import singularity_margin
from conebot.planning.cell import Cell
from conebot.planning.contacts import Clearance, check_collisions
from conebot.planning.plan import Plan, Segment
from conebot.trajectory import Law, Move, plan_move
from conebot.trajectory.profile import Side

MARGIN_SAMPLES = 65
"""Samples per move for the singularity-margin check (then refined around the minimum)."""
ACCEL_SAMPLES = 257
"""Samples per move for the cone-acceleration maximum (then refined around the peak)."""
VIA_GRID = 24
"""Elbow angles tried for a via configuration."""
CONE_SAFETY = 1.0 + 1e-9
"""The slow-down factor is inflated by this so round-off never leaves the bound exceeded."""

# ---------------------------------------------------------------------------------------------
# moves between configurations


def _min_margin(cell: Cell, qa: FloatArray, qb: FloatArray) -> float:
    """Smallest singularity margin [m] on the straight segment qa → qb.

    Two vectorised passes: MARGIN_SAMPLES points on the segment, then as many again across
    the two intervals around the smallest (step ~1/2000 of the move).
    """
    arm = cell.arm
    d = (qb - qa)[:3]
    s = np.linspace(0.0, 1.0, MARGIN_SAMPLES)
    m = singularity_margin(arm, qa[None, :3] + s[:, None] * d)
    k = int(np.argmin(m))
    lo, hi = s[max(k - 1, 0)], s[min(k + 1, len(s) - 1)]
    s2 = np.linspace(lo, hi, MARGIN_SAMPLES)
    m2 = singularity_margin(arm, qa[None, :3] + s2[:, None] * d)
    return float(min(m[k], np.min(m2)))


def max_cone_accel(cell: Cell, move: Move, *, refine: bool = True) -> float:
    """Largest TCP acceleration magnitude [m/s²] along a move.

    ACCEL_SAMPLES points plus both one-sided limits at the law's breakpoints (where the
    acceleration steps, the peak is often a left limit), a second vectorised pass around the
    peak, and (``refine=True``) a bounded Brent search on each side of it, so the maximum is
    found to ~1e-12 in time.
    """
    from scipy.optimize import minimize_scalar  # only cells with a cone bound need it

    arm = cell.arm
    T = move.duration
    if T == 0.0:
        return 0.0

    def acc(tt: ArrayLike, side: Side = "right") -> FloatArray:
        q, qd, qdd, _ = move.evaluate(tt, side)
        a = tcp_velocity_acceleration(arm, q, qd, qdd)[1]
        out: FloatArray = np.sqrt(np.einsum("...i,...i->...", a, a))
        return out

    t = np.union1d(np.linspace(0.0, T, ACCEL_SAMPLES), move.profile.t)
    a = np.maximum(acc(t), acc(t, "left"))  # both limits at every breakpoint
    k = int(np.argmax(a))
    lo, hi = t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)]
    t2 = np.linspace(lo, hi, ACCEL_SAMPLES)
    a2 = acc(t2)
    k2 = int(np.argmax(a2))
    best = float(max(a[k], a2[k2]))
    if refine:
        for lo2, hi2 in ((t2[max(k2 - 1, 0)], t2[k2]), (t2[k2], t2[min(k2 + 1, len(t2) - 1)])):
            if hi2 > lo2:
                res = minimize_scalar(
                    lambda x: -float(acc(np.array([x]))[0]), bounds=(lo2, hi2),
                    method="bounded", options={"xatol": 1e-12},
                )  # fmt: skip
                best = max(best, -float(res.fun))
    return best


def cone_limited(cell: Cell, move: Move, *, refine: bool) -> Move:
    """The move slowed just enough that its TCP acceleration stays within the cone bound."""
    limit = cell.cone_accel_max_mps2
    if limit is None or move.duration == 0.0:
        return move
    amax = max_cone_accel(cell, move, refine=refine)
    if amax <= limit:
        return move
    return move.slowed(math.sqrt(amax / limit) * CONE_SAFETY)


@dataclass(frozen=True, slots=True)
class Leg:
    """A way between two configurations: one or more rest-to-rest moves.

    Attributes:
        moves: The moves, in order.
        duration: Their total duration [s].
        slowdown: Time the cone bound added [s].
        via: Whether the leg goes through a via configuration.
    """

    moves: tuple[Move, ...]
    duration: float
    slowdown: float
    via: bool


def best_leg(cell: Cell, qa: FloatArray, qb: FloatArray, law: Law) -> Leg | str:
    """The fastest feasible way from qa to qb: straight, or through a via point; else a reason."""
    straight = straight_leg(cell, qa, qb, law)
    if isinstance(straight, Leg):
        return straight
    best: Leg | None = None
    arm = cell.arm
    mid = 0.5 * (qa + qb)
    for e in np.linspace(-math.pi, math.pi, VIA_GRID, endpoint=False):
        qv = level_configuration(arm, [mid[0], mid[1], e + math.pi / 2 + arm.gamma])
        if not arm.limits.within(qv):
            continue
        first = straight_leg(cell, qa, qv, law)
        second = straight_leg(cell, qv, qb, law)
        if isinstance(first, Leg) and isinstance(second, Leg):
            cand = Leg(
                first.moves + second.moves,
                first.duration + second.duration,
                first.slowdown + second.slowdown,
                True,
            )
            if best is None or cand.duration < best.duration:
                best = cand
    return best if best is not None else f"{straight}, and no via configuration avoids it"


def straight_leg(cell: Cell, qa: FloatArray, qb: FloatArray, law: Law) -> Leg | str:
    """The straight move from ``qa`` to ``qb`` (slowed for the cone bound), or why not.

    Returns a reason instead when the move passes closer to a singular set than the cell's
    singularity margin; the cone-bound slow-down here ranks legs and is made exact later.
    """
    m = _min_margin(cell, qa, qb)
    if m < cell.singularity_margin_m:
        return (
            f"the straight move passes {m:.4g} m from a singular set (margin required "
            f"{cell.singularity_margin_m:g} m)"
        )
    move = plan_move(qa, qb, cell.arm.limits, law)
    slowed = cone_limited(cell, move, refine=False)  # for ranking; made exact in _assemble
    return Leg((slowed,), slowed.duration, slowed.duration - move.duration, False)




DETOUR_STEPS_RAD = (-0.8, -0.4, 0.0, 0.4, 0.8)
"""Offsets of the detour lattice around the midpoint, per joint q1, q2, q3 [rad]."""
DETOUR_BUDGET = 16
"""Lattice points tried (shortest detours first) before a blocked leg is given up."""
SCREEN_SAMPLES = 48
SCREEN_MARGIN_M = 0.01
"""A detour whose samples come within clearance + this of a fixture is not tried further."""


def _clear(cell: Cell, moves: tuple[Move, ...]) -> bool:
    """Whether rest-to-rest moves keep the cell's clearance (continuous-time check), after a
    cheap screen on SCREEN_SAMPLES instants per move that rejects near misses early."""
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
        near = [sphere_box(pts, radii, box).distance.min() for box in g.boxes]
        if g.floor is not None:
            near.append(float((pts[..., 2] - radii).min() - g.floor.offset))
        if near and min(near) < cell.clearance_m + SCREEN_MARGIN_M:
            return False
    segs, t = [], 0.0
    for mv in moves:
        segs.append(Segment("move", t, mv.duration, "a", "b", "detour", mv.q_from, mv.q_to, mv))
        t += mv.duration
    plan = Plan((), cell.name, moves[0].law, tuple(segs), (), t, 0.0, ())
    return check_collisions(plan, cell, (), Clearance(cell.clearance_m)).collision_free


def detour_leg(cell: Cell, qa: FloatArray, qb: FloatArray, law: Law) -> Leg | str:
    """The fastest two-move way from qa to qb through one lattice via that keeps the
    clearance and the singularity margin; else a reason (see the module docstring)."""
    arm = cell.arm
    mid = 0.5 * (qa + qb)[:3]
    cands = []
    for d in itertools.product(DETOUR_STEPS_RAD, repeat=3):
        if not any(d):
            continue
        qv = level_configuration(arm, mid + np.array(d))
        if arm.limits.within(qv):
            cands.append((float(np.abs(qv - qa).sum() + np.abs(qb - qv).sum()), qv))
    cands.sort(key=lambda c: c[0])
    best: Leg | None = None
    for _, qv in cands[:DETOUR_BUDGET]:
        first, second = straight_leg(cell, qa, qv, law), straight_leg(cell, qv, qb, law)
        if not (isinstance(first, Leg) and isinstance(second, Leg)):
            continue
        moves = first.moves + second.moves
        if best is not None and first.duration + second.duration >= best.duration:
            continue
        if _clear(cell, moves):
            best = Leg(moves, first.duration + second.duration,
                       first.slowdown + second.slowdown, True)  # fmt: skip
    if best is None:
        n = min(len(cands), DETOUR_BUDGET)
        return f"no detour through {n} lattice vias keeps the clearance"
    return best
