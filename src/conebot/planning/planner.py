"""Order → plan: a timeline of level-cone moves and dwells through the cell, minimum-time.

The route is home → cone → each flavor in the customer's order (flavor 1 at the bottom) →
customer → home, dwelling at every station. Every move is a synchronized straight line in
joint space (:mod:`conebot.trajectory.move`), so the cone stays exactly level; its time law
is the minimum-time one for the chosen law and the joint limits, joint 4 included.

* **Branches.** A station given by a TCP position has up to four IK branches. The cost of a
  move depends only on its two ends, so the cheapest branch per visit is found exactly by
  dynamic programming over the route (home's branch is shared by the start and the end, so
  that cycles repeat).
* **Singularities.** A move whose straight line passes closer than the cell's margin to a
  singular set is replaced by two moves through a via configuration (the elbow bent the
  other way, searched on a grid); if none works the order is infeasible, with the reason.
* **Cone acceleration.** Where the cell bounds the TCP acceleration, each move's law is
  slowed uniformly by ``k = √(a_max / a_cone)`` (accelerations scale with 1/k², so the bound
  then holds exactly with equality at the worst instant); the time this costs is reported.
  The maximum is found by dense sampling plus a bounded 1-D refinement.
* **Verification.** :func:`conebot.planning.verify.verify_plan` re-checks every plan;
  :func:`plan_order` returns only plans that pass, carrying the report, and raises
  :class:`~conebot.errors.InfeasibleError` (with the report) otherwise.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.errors import InfeasibleError, InputError
from conebot.model.kinematics import level_configuration, tcp_velocity_acceleration
from conebot.model.singularity import singularity_margin
from conebot.planning.cell import Cell, parse_order
from conebot.planning.plan import Plan, Segment, route, station_label
from conebot.planning.verify import verify_plan
from conebot.trajectory import LAWS, Law, Move, plan_move
from conebot.trajectory.profile import Side

MARGIN_SAMPLES = 65
"""Samples per move for the singularity-margin check (then refined around the minimum)."""
ACCEL_SAMPLES = 257
"""Samples per move for the cone-acceleration maximum (then refined around the peak)."""
VIA_GRID = 24
"""Elbow angles tried for a via configuration."""
MAX_REROUTES = 32
"""How often the planner forbids a leg that came too close to a fixture and routes again."""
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


def _cone_limited(cell: Cell, move: Move, *, refine: bool) -> Move:
    """The move slowed just enough that its TCP acceleration stays within the cone bound."""
    limit = cell.cone_accel_max_mps2
    if limit is None or move.duration == 0.0:
        return move
    amax = max_cone_accel(cell, move, refine=refine)
    if amax <= limit:
        return move
    return move.slowed(math.sqrt(amax / limit) * CONE_SAFETY)


@dataclass(frozen=True, slots=True)
class _Leg:
    moves: tuple[Move, ...]
    duration: float
    slowdown: float
    via: bool


def _leg(cell: Cell, qa: FloatArray, qb: FloatArray, law: Law) -> _Leg | str:
    """The fastest feasible way from qa to qb: straight, or through a via point; else a reason."""
    straight = _straight(cell, qa, qb, law)
    if isinstance(straight, _Leg):
        return straight
    best: _Leg | None = None
    arm = cell.arm
    mid = 0.5 * (qa + qb)
    for e in np.linspace(-math.pi, math.pi, VIA_GRID, endpoint=False):
        qv = level_configuration(arm, [mid[0], mid[1], e + math.pi / 2 + arm.gamma])
        if not arm.limits.within(qv):
            continue
        first = _straight(cell, qa, qv, law)
        second = _straight(cell, qv, qb, law)
        if isinstance(first, _Leg) and isinstance(second, _Leg):
            cand = _Leg(
                first.moves + second.moves,
                first.duration + second.duration,
                first.slowdown + second.slowdown,
                True,
            )
            if best is None or cand.duration < best.duration:
                best = cand
    return best if best is not None else f"{straight}, and no via configuration avoids it"


def _straight(cell: Cell, qa: FloatArray, qb: FloatArray, law: Law) -> _Leg | str:
    m = _min_margin(cell, qa, qb)
    if m < cell.singularity_margin_m:
        return (
            f"the straight move passes {m:.4g} m from a singular set (margin required "
            f"{cell.singularity_margin_m:g} m)"
        )
    move = plan_move(qa, qb, cell.arm.limits, law)
    slowed = _cone_limited(cell, move, refine=False)  # for ranking; made exact in _assemble
    return _Leg((slowed,), slowed.duration, slowed.duration - move.duration, False)


# ---------------------------------------------------------------------------------------------
# the order


def default_law(cell: Cell) -> Law:
    """The strongest law that honours every finite limit of the cell's arm."""
    lim = cell.arm.limits
    if any(math.isfinite(j) for j in lim.jerk):
        return "jerk"
    if any(math.isfinite(v) for v in lim.velocity):
        return "trapezoid"
    return "bang-bang"


def plan_order(
    order: tuple[str, ...] | list[str],
    cell: Cell,
    *,
    law: Law | None = None,
    home_q: ArrayLike | None = None,
) -> Plan:
    """Plan one order cycle on a cell, minimum-time, then verify it independently.

    Validate → calculate → query: the order and options are validated, the plan computed,
    then :func:`~conebot.planning.verify.verify_plan` checks it; the plan is returned with
    its report in :attr:`Plan.verification`, and only if it passed.

    Args:
        order: 1–3 flavor names from the cell's menu (case-insensitive, repeats allowed).
        cell: The cell.
        law: ``"bang-bang"``, ``"trapezoid"`` or ``"jerk"``; default: :func:`default_law`.
        home_q: Start (and end) at this home configuration — the one the previous cycle ended
            at, when home is a position station with several IK branches. Default: the best.

    Raises:
        OrderError: A malformed order.
        InfeasibleError: No feasible plan (singular sets, limits), or the best one takes
            longer than the cell's ``max_cycle_s``, or fails verification; the message says
            why and ``report`` holds the verifier's report where there is one.

    Example:
        >>> from conebot.config import default_cell
        >>> plan = plan_order(["vanilla", "chocolate", "mango"], default_cell())
        >>> plan.cycle_time_s < 60, plan.verification.ok
        (True, True)
    """
    flavors = parse_order(cell, list(order))
    use_law: Law = law if law is not None else default_law(cell)
    if use_law not in LAWS:
        raise InputError(f"law must be one of {', '.join(LAWS)}, got {use_law!r}")
    stops = route(flavors)
    options = [cell.station(s).options for s in stops]
    cache: dict[tuple[int, int, int], _Leg | str] = {}

    def leg(i: int, a: int, b: int) -> _Leg | str:
        key = (i, a, b)
        if key not in cache:
            cache[key] = _leg(cell, options[i][a], options[i + 1][b], use_law)
        return cache[key]

    homes = list(range(len(options[0])))
    if home_q is not None:
        hq = np.asarray(home_q, dtype=np.float64)
        homes = [h for h in homes if float(np.max(np.abs(options[0][h] - hq))) <= 1e-9]
        if not homes:
            raise InputError(
                f"home_q = {hq.tolist()} is not one of the home station's configurations"
            )
    for _ in range(MAX_REROUTES + 1):
        best, reasons = _best_route(stops, options, homes, leg)
        if best is None:
            why = "; ".join(dict.fromkeys(reasons)) or "no feasible route"
            raise InfeasibleError(
                f"order {' '.join(flavors)} cannot be served on cell '{cell.name}': {why}"
            )
        _, choice, legs = best
        plan, spans = _assemble(cell, flavors, stops, choice, legs, use_law)
        if plan.cycle_time_s > cell.max_cycle_s:
            raise InfeasibleError(
                f"order {' '.join(flavors)} takes {plan.cycle_time_s:.3f} s on cell "
                f"'{cell.name}', over its max_cycle_s = {cell.max_cycle_s:g} s"
            )
        report = verify_plan(plan, cell)
        if report.ok:
            return replace(plan, verification=report)
        others = [k for k, ok in report.checks.items() if not ok and k != "clearance_ok"]
        if others or not report.contacts:
            break
        # a leg comes too close to a fixture: forbid that leg (that pair of IK branches) and
        # route again; other branches may pass the fixture
        for t0, _t1, shape, fixture, dist in report.contacts:
            k = min(range(len(spans)), key=lambda j: _gap(spans[j], t0))
            cache[(k, choice[k], choice[k + 1])] = (
                f"{shape} would come {dist:.4g} m from {fixture} (clearance "
                f"{cell.clearance_m:g} m) on the straight move"
            )
    raise InfeasibleError(
        f"order {' '.join(flavors)}: the plan fails verification: " + "; ".join(report.failures),
        report,
    )


def _gap(span: tuple[float, float], t: float) -> float:
    """How far t lies outside the interval [span] (0 inside)."""
    return max(span[0] - t, t - span[1], 0.0)


def _best_route(
    stops: tuple[str, ...], options: list[FloatArray], homes: list[int],
    leg: Callable[[int, int, int], _Leg | str],
) -> tuple[tuple[float, list[int], list[_Leg]] | None, list[str]]:  # fmt: skip
    """The fastest choice of one option per stop (Viterbi; home's option is shared by the start
    and the end), its legs, and why the legs that could not be used were refused."""
    best: tuple[float, list[int], list[_Leg]] | None = None
    reasons: list[str] = []
    for h in homes:
        # option at stop i -> (time, choices, legs)
        cost: dict[int, tuple[float, list[int], list[_Leg]]] = {h: (0.0, [h], [])}
        for i in range(len(stops) - 1):
            nxt: dict[int, tuple[float, list[int], list[_Leg]]] = {}
            targets = [h] if i + 1 == len(stops) - 1 else range(len(options[i + 1]))
            for b in targets:
                for a, (c, ch, legs) in cost.items():
                    lg = leg(i, a, b)
                    if isinstance(lg, str):
                        reasons.append(f"{stops[i]} → {stops[i + 1]}: {lg}")
                        continue
                    total = c + lg.duration
                    if b not in nxt or total < nxt[b][0]:
                        nxt[b] = (total, [*ch, b], [*legs, lg])
            cost = nxt
            if not cost:
                break
        if h in cost and (best is None or cost[h][0] < best[0]):
            best = cost[h]
    return best, reasons


def _assemble(
    cell: Cell, flavors: tuple[str, ...], stops: tuple[str, ...], choice: list[int],
    legs: list[_Leg], law: Law,
) -> tuple[Plan, list[tuple[float, float]]]:  # fmt: skip
    """The plan of the chosen legs, and each leg's time span [s] (its moves)."""
    spans: list[tuple[float, float]] = []
    segs: list[Segment] = []
    t = 0.0
    arrivals: list[tuple[str, FloatArray]] = []
    branches: list[str] = []
    slowdown = 0.0
    order_pos = {i + 2: i + 1 for i in range(len(flavors))}
    for i, stop in enumerate(stops):
        st = cell.station(stop)
        q = st.options[choice[i]]
        if i > 0:
            lg = legs[i - 1]
            t_leg = t
            for m_idx, mv0 in enumerate(lg.moves):
                mv = _cone_limited(cell, mv0, refine=True)  # exact on the chosen moves
                slowdown += lg.slowdown * (m_idx == 0) + (mv.duration - mv0.duration)
                if mv.duration > 0:
                    origin = stops[i - 1] if m_idx == 0 else "via"
                    target = stop if m_idx == len(lg.moves) - 1 else "via"
                    segs.append(
                        Segment(
                            "move",
                            t,
                            mv.duration,
                            origin,
                            target,
                            f"to {stop}",
                            mv.q_from,
                            mv.q_to,
                            mv,
                        )
                    )
                    t += mv.duration
            spans.append((t_leg, t))
        arrivals.append((stop, q))
        branches.append(st.branches[choice[i]])
        if st.dwell_s > 0 and not (i == 0):
            segs.append(
                Segment(
                    "dwell", t, st.dwell_s, stop, stop, station_label(stop, order_pos.get(i)), q, q
                )
            )
            t += st.dwell_s
    if not segs:  # degenerate: nothing moves and nothing dwells
        q0 = arrivals[0][1]
        segs.append(Segment("dwell", 0.0, 0.0, "home", "home", "at home", q0, q0))
    plan = Plan(flavors, cell.name, law, tuple(segs), tuple(arrivals), t, slowdown, tuple(branches))
    return plan, spans


def all_orders(cell: Cell) -> list[tuple[str, ...]]:
    """Every possible order (1–3 flavors, repeats allowed): 39 for a 3-flavor menu."""
    out: list[tuple[str, ...]] = []
    for n in range(1, 4):
        out.extend(itertools.product(cell.menu, repeat=n))
    return out
