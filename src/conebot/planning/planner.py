"""Order → plan: a timeline of level-cone moves and dwells through the cell, minimum-time.

The route is home → cone → each flavor (flavor 1 at the bottom) → customer → home, dwelling at
every station; every move is a synchronized straight line in joint space, so the cone stays
exactly level, under the minimum-time law for the joint limits. The cheapest IK branch per
visit is found exactly by dynamic programming over the route; a move too near a singular set
goes through a via, a leg too near a fixture round a detour (:mod:`conebot.planning.detours`),
else the lattice search's path (:mod:`conebot.planning.roadmap`); the chosen moves are timed
for the cone bound (:mod:`conebot.planning.legs`) and the people sensor's range
(:mod:`conebot.planning.sensing`). :func:`plan_order` returns only plans that pass
:func:`~conebot.planning.verify.verify_plan`, carrying the report, and raises
:class:`~conebot.errors.InfeasibleError` otherwise. In full: docs/planning.md.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.dynamics.feasibility import RETIME_ROUNDS, move_time_scales, retime_scales, slowed_plan
from conebot.errors import InfeasibleError, InputError
from conebot.model.cell import Cell, parse_order
from conebot.planning.detours import detour_leg
from conebot.planning.legs import Leg, best_leg, cone_limited, min_margins
from conebot.planning.roadmap import Fallback
from conebot.planning.sensing import sensing_limited
from conebot.planning.stops import route, station_label
from conebot.planning.verify import clearance_contacts, verify_plan
from conebot.trajectory import LAWS, Law, Move
from conebot.trajectory.plan import Plan, Segment, shared_work

MAX_REROUTES = 8
"""How often the planner replaces a leg that came too close to a fixture and routes again."""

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
    cache: dict[tuple[int, int, int], Leg | str] = {}
    keys = [
        (i, a, b)
        for i in range(len(stops) - 1)
        for a in range(len(options[i]))
        for b in range(len(options[i + 1]))
    ]
    margins = dict(
        zip(
            keys,
            min_margins(
                cell,
                np.array([options[i][a] for i, a, _ in keys]),
                np.array([options[i + 1][b] for i, _, b in keys]),
            ).tolist(),
            strict=True,
        )
    )

    fallback = Fallback(cell, use_law)  # the lattice search, where nothing else serves a leg

    def leg(i: int, a: int, b: int) -> Leg | str:
        key = (i, a, b)
        if key not in cache:
            qa, qb = options[i][a], options[i + 1][b]
            lg = best_leg(cell, qa, qb, use_law, margins[key])
            cache[key] = fallback(qa, qb, lg) if isinstance(lg, str) else lg
        return cache[key]

    homes = list(range(len(options[0])))
    if home_q is not None:
        hq = np.asarray(home_q, dtype=np.float64)
        homes = [h for h in homes if float(np.max(np.abs(options[0][h] - hq))) <= 1e-9]
        if not homes:
            raise InputError(
                f"home_q = {hq.tolist()} is not one of the home station's configurations"
            )
    with shared_work():  # a plan's contact check is made once (clearance_contacts, verify)
        return _reroute(cell, flavors, stops, options, homes, leg, cache, use_law, fallback)


def _reroute(
    cell: Cell,
    flavors: tuple[str, ...],
    stops: tuple[str, ...],
    options: list[FloatArray],
    homes: list[int],
    leg: Callable[[int, int, int], Leg | str],
    cache: dict[tuple[int, int, int], Leg | str],
    use_law: Law,
    fallback: Fallback,
) -> Plan:
    """Route, assemble and verify; where the plan comes too close to a fixture, replace the
    blocked legs in ``cache`` (a detour, else the fallback's path, or the reason there is
    none) and route again."""
    timed: dict[int, tuple[Move, Move]] = {}  # the chosen moves, timed, across reroutes
    for _ in range(MAX_REROUTES + 1):
        best, reasons = _best_route(stops, options, homes, leg)
        if best is None:
            why = "; ".join(dict.fromkeys(reasons)) or "no feasible route"
            raise InfeasibleError(
                f"order {' '.join(flavors)} cannot be served on cell '{cell.name}': {why}"
            )
        _, choice, legs = best
        plan, spans = _assemble(cell, flavors, stops, choice, legs, use_law, timed)
        if plan.cycle_time_s > cell.max_cycle_s:
            raise InfeasibleError(
                f"order {' '.join(flavors)} takes {plan.cycle_time_s:.3f} s on cell "
                f"'{cell.name}', over its max_cycle_s = {cell.max_cycle_s:g} s"
                + (
                    f" (the {cell.ssm.sensing_range_m:g} m sensing range adds "
                    f"{plan.sensing_slowdown_s:.3f} s)"
                    if plan.sensing_slowdown_s > 0
                    else ""
                )
            )
        # the verifier's clearance check alone first: a plan with contacts is rerouted
        # without the rest of the verification (most of its cost), which only the final
        # plan needs
        contacts = clearance_contacts(plan, cell)
        if not contacts:
            report = verify_plan(plan, cell)
            for _ in range(RETIME_ROUNDS):  # issue 13: slow the moves the motors cannot drive
                if not all(math.isfinite(k) for k in report.torque_slowdowns):
                    move_time_scales(plan, cell.arm)  # raises, naming joint, time and torque
                scales = retime_scales(report.torque_slowdowns)
                if scales is None:
                    break
                plan = slowed_plan(plan, scales)
                report = verify_plan(plan, cell)  # at other points of the slowed path
            if report.ok:
                return replace(plan, verification=report)
            others = [k for k, ok in report.checks.items() if not ok and k != "clearance_ok"]
            if others or not report.contacts:
                break
            contacts = report.contacts
        # a leg comes too close to a fixture: go around it (a detour through a via) or, where
        # none keeps the clearance, forbid that leg (that pair of IK branches); route again
        worst: dict[int, tuple[float, str, str]] = {}  # per blocked leg: its closest contact
        for t0, _t1, shape, fixture, dist in contacts:
            k = min(range(len(spans)), key=lambda j: _gap(spans[j], t0))
            if k not in worst or dist < worst[k][0]:
                worst[k] = (dist, shape, fixture)
        for k, (dist, shape, fixture) in worst.items():
            key = (k, choice[k], choice[k + 1])
            blocked = (
                f"{shape} comes {dist:.4g} m from {fixture} (clearance {cell.clearance_m:g} m)"
            )
            previous = cache.get(key)
            if isinstance(previous, Leg) and previous.kind not in ("detour", "roadmap"):
                qa, qb = options[k][choice[k]], options[k + 1][choice[k + 1]]
                around = detour_leg(cell, qa, qb, use_law)
                cache[key] = (
                    around if isinstance(around, Leg) else fallback(qa, qb, f"{blocked}; {around}")
                )
            else:
                cache[key] = f"{blocked} even through a detour"
    else:  # out of reroutes: the last plan's full report says why
        report = verify_plan(plan, cell)
    raise InfeasibleError(
        f"order {' '.join(flavors)}: the plan fails verification: " + "; ".join(report.failures),
        report,
    )


def _gap(span: tuple[float, float], t: float) -> float:
    """How far t lies outside the interval [span] (0 inside)."""
    return max(span[0] - t, t - span[1], 0.0)


def _best_route(
    stops: tuple[str, ...],
    options: list[FloatArray],
    homes: list[int],
    leg: Callable[[int, int, int], Leg | str],
) -> tuple[tuple[float, list[int], list[Leg]] | None, list[str]]:
    """The fastest choice of one option per stop (Viterbi; home's option is shared by the start
    and the end), its legs, and why the legs that could not be used were refused."""
    best: tuple[float, list[int], list[Leg]] | None = None
    reasons: list[str] = []
    for h in homes:
        # option at stop i -> (time, choices, legs)
        cost: dict[int, tuple[float, list[int], list[Leg]]] = {h: (0.0, [h], [])}
        for i in range(len(stops) - 1):
            nxt: dict[int, tuple[float, list[int], list[Leg]]] = {}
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
    cell: Cell,
    flavors: tuple[str, ...],
    stops: tuple[str, ...],
    choice: list[int],
    legs: list[Leg],
    law: Law,
    timed: dict[int, tuple[Move, Move]],
) -> tuple[Plan, list[tuple[float, float]]]:
    """The plan of the chosen legs, and each leg's time span [s] (its moves). ``timed`` keeps
    each move's exact cone-bound timing by the move's id (with the move, so an id reused by a
    new object is not mistaken for it): a reroute re-times only the legs it changed."""
    spans: list[tuple[float, float]] = []
    segs: list[Segment] = []
    t = 0.0
    arrivals: list[tuple[str, FloatArray]] = []
    branches: list[str] = []
    slowdown = sensing = 0.0
    order_pos = {i + 2: i + 1 for i in range(len(flavors))}
    for i, stop in enumerate(stops):
        st = cell.station(stop)
        q = st.options[choice[i]]
        if i > 0:
            lg = legs[i - 1]
            t_leg = t
            for m_idx, mv0 in enumerate(lg.moves):
                hit = timed.get(id(mv0))
                if hit is None or hit[0] is not mv0:
                    hit = timed[id(mv0)] = (mv0, cone_limited(cell, mv0, refine=True))
                mv = hit[1]  # exact on the chosen moves
                slowdown += mv.duration - mv0.duration
                seen = sensing_limited(cell, mv)  # the people sensor's range (issue 27)
                if isinstance(seen, str):
                    why = f"{seen} (the move to {stop})"
                    raise InfeasibleError(
                        f"order {' '.join(flavors)} cannot be served on cell '{cell.name}': {why}"
                    )
                sensing += seen[0].duration - mv.duration
                mv = seen[0]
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
    plan = Plan(
        flavors,
        cell.name,
        law,
        tuple(segs),
        tuple(arrivals),
        t,
        slowdown,
        tuple(branches),
        sensing_slowdown_s=sensing,
    )
    return plan, spans


def all_orders(cell: Cell) -> list[tuple[str, ...]]:
    """Every possible order (1–3 flavors, repeats allowed): 39 for a 3-flavor menu."""
    out: list[tuple[str, ...]] = []
    for n in range(1, 4):
        out.extend(itertools.product(cell.menu, repeat=n))
    return out
