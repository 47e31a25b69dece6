"""The route a motion takes, derived from the motion: its stops, the stations they are at,
the rests there, and the clearance windows those stations allow — for an order's cycle
(:func:`route_checks`) and for a recovery move from wherever the arm is (:func:`recovery_checks`);
and the route an order should take (:func:`route`) with what the arm does at each stop.

Used by :func:`conebot.planning.verify.verify_plan`; nothing here trusts the plan's claims
except to compare them with what the motion does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.clearance import Clearance
from conebot.errors import OrderError
from conebot.model.cell import Cell, parse_order, stations_at
from conebot.trajectory.plan import Plan

ARRIVAL_TOL = 1e-9
"""A stop is at a station when its joints (or its TCP, by FK) are this close [rad, m]."""
CONTINUITY_TOL = 1e-9
REST_TOL = 1e-9
"""The arm is at rest when no joint moves faster than this [rad/s]."""
DWELL_TOL_S = 1e-9


def route(order: tuple[str, ...]) -> tuple[str, ...]:
    """Stations visited by an order: home, cone, the flavors, customer, home."""
    return ("home", "cone", *order, "customer", "home")


def station_label(stop: str, order_pos: int | None) -> str:
    """What the arm does while dwelling at a stop ("dispensing mango (flavor 3)")."""
    if stop == "cone":
        return "picking up a cone"
    if stop == "customer":
        return "handing over"
    if stop == "home":
        return "at home"
    return f"dispensing {stop}" + (f" (flavor {order_pos})" if order_pos else "")


@dataclass(frozen=True, slots=True)
class Recovery:
    """What a recovery move must do: leave ``start`` at rest and end at ``goal`` at rest.

    Attributes:
        start: Where the arm is (measured) (4,) [rad]: the motion must start there.
        goal: The station it must end at ("home", or a discard station).
        payload_kg: The mass the arm holds throughout (a cone and its portions) [kg].
        near: Stations whose fixture allowance (``near``/``near_clearance_m``) applies until
            the motion's first stop after the start (the arm stopped at or beside them).
    """

    start: FloatArray
    goal: str
    payload_kg: float = 0.0
    near: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class Stop:
    """Where the motion stands still: a configuration, from when, for how long, and the
    stations of the cell it is at (:func:`~conebot.model.cell.stations_at`)."""

    q: np.ndarray
    start_s: float
    rest_s: float
    stations: tuple[str, ...] = ()


def derive_stops(
    plan: Plan, cell: Cell, t: np.ndarray, q: np.ndarray, qd: np.ndarray, end_s: float
) -> list[Stop]:
    """The motion's stops, derived from the samples: a stop is a maximal run of segments in
    which nothing moves, from one segment boundary to another (zero long where one move meets
    the next). Every boundary belongs to exactly one stop."""
    still = []
    for seg in plan.segments:  # t is sorted: a segment's samples are a slice of it
        lo = int(np.searchsorted(t, seg.start_s, "left"))
        hi = int(np.searchsorted(t, seg.start_s + seg.duration_s, "right"))
        if hi <= lo:
            still.append(True)
            continue
        still.append(
            float(np.max(np.abs(qd[lo:hi]))) <= REST_TOL
            and float(np.max(np.ptp(q[lo:hi], axis=0))) <= ARRIVAL_TOL
        )
    n = len(plan.segments)
    bounds = [seg.start_s for seg in plan.segments] + [end_s]
    runs: list[tuple[int, int]] = []  # (first boundary, last) of each stop
    i = 0
    while i <= n:
        j = i
        while j < n and still[j]:
            j += 1
        runs.append((i, j))
        i = j + 1  # segment j moves: the next stop starts where it ends
    at = np.array([bounds[i] for i, _ in runs])
    q_at = plan.evaluate(at)[0]  # at a segment's start: the segment that starts there...
    if runs[-1][0] == n:  # ...but the cycle's end: the last segment's end
        q_at[-1] = plan.evaluate(at[-1:], "left")[0][0]
    at_st = stations_at(cell, q_at, ARRIVAL_TOL)
    return [
        Stop(q_at[k], bounds[i], bounds[j] - bounds[i], at_st[k]) for k, (i, j) in enumerate(runs)
    ]


def route_checks(
    plan: Plan, cell: Cell, stops: list[Stop], end_s: float
) -> tuple[list[str], list[str], list[float]]:
    """Failures of the derived route, the stations visited, and the rest at each."""
    bad: list[str] = []
    try:
        full = route(parse_order(cell, list(plan.order), where="plan.order"))
    except OrderError as exc:
        return [str(exc)], [], []
    # the cycle starts at home (no dwell); a station visited twice in a row (a repeated flavor)
    # is one stop, as long as both dwells together
    expected: list[str] = []
    need: list[float] = []
    for i, name in enumerate(full):
        dwell = cell.station(name).dwell_s if i > 0 else 0.0
        if expected and expected[-1] == name:
            need[-1] += dwell
        else:
            expected.append(name)
            need.append(dwell)
    visited: list[str] = []
    rests: list[float] = []
    at: list[Stop] = []
    for s in stops:
        hits = s.stations
        if not hits:
            if s.rest_s > DWELL_TOL_S:
                bad.append(
                    f"the arm stands still {s.rest_s:.3f} s from {s.start_s:.3f} s at "
                    f"q = {np.round(s.q, 6).tolist()}, which is no station"
                )
            continue  # a via point
        i = len(visited)
        want = expected[i] if i < len(expected) else None
        visited.append(want if want in hits else hits[0])
        rests.append(s.rest_s)
        at.append(s)
    if visited != list(expected):
        bad.append(
            f"the motion visits {' → '.join(visited) or 'no station'}, but order "
            f"{' '.join(plan.order)} needs {' → '.join(expected)}"
        )
    if not stops or stops[0].start_s > CONTINUITY_TOL or "home" not in stops[0].stations:
        bad.append("the cycle does not start at home at rest")
    last = stops[-1] if stops else None
    if (
        last is None
        or abs(last.start_s + last.rest_s - end_s) > CONTINUITY_TOL
        or ("home" not in last.stations)
    ):
        bad.append(f"the cycle does not end at home at rest (the motion ends at {end_s:.6f} s)")
    for i, (name, rest) in enumerate(zip(visited, rests, strict=True)):
        if i < len(need) and name == expected[i] and rest < need[i] - DWELL_TOL_S:
            bad.append(
                f"the arm rests {rest:.6f} s at {name} (stop {i + 1}); the cell's "
                f"dwell_s there adds up to {need[i]:g} s"
            )
        elif i < len(need) and name == expected[i] and rest > need[i] + DWELL_TOL_S:
            # a longer rest at a nozzle is a bigger portion (a duplicated dwell: a double
            # one); only the SSM lengthens a rest, at run time, never the plan
            bad.append(
                f"the arm rests {rest:.6f} s at {name} (stop {i + 1}), longer than "
                f"the cell's dwell_s there ({need[i]:g} s)"
            )
    # the plan's claims, compared with what the motion does
    arrivals = [
        (n, qc) for k, (n, qc) in enumerate(plan.arrivals) if k == 0 or n != plan.arrivals[k - 1][0]
    ]
    claimed = [n for n, _ in arrivals]
    if claimed != visited:
        bad.append(
            f"plan.arrivals claims {' → '.join(claimed)}; the motion visits {' → '.join(visited)}"
        )
    else:
        for (n, qc), s in zip(arrivals, at, strict=True):
            if float(np.max(np.abs(np.asarray(qc) - s.q))) > ARRIVAL_TOL:
                bad.append(
                    f"plan.arrivals claims the arm reaches {n} at "
                    f"{np.round(qc, 6).tolist()}; it stops at {np.round(s.q, 6).tolist()}"
                )
    dwells = [seg for seg in plan.segments if seg.kind == "dwell"]
    dwelt = stations_at(
        cell,
        np.array([np.asarray(seg.q_from, dtype=np.float64).reshape(4) for seg in dwells]),
        ARRIVAL_TOL,
    )
    for seg, here in zip(dwells, dwelt, strict=True):
        if seg.origin in cell.stations:
            if seg.origin not in here:
                bad.append(f"the dwell '{seg.label}' is not at station {seg.origin}")
        else:
            bad.append(f"the dwell '{seg.label}' names no station of the cell ({seg.origin!r})")
    return bad, visited, rests


def claim_checks(plan: Plan) -> list[str]:
    """Failures of the segments' claimed ends (``q_from``, ``q_to``), compared with where the
    motion is at each segment's start and end: consumers of a plan (exports, the shop) read
    the claims; the motion is what the verifier checks everywhere else."""
    if not plan.segments:
        return []
    starts = np.array([seg.start_s for seg in plan.segments], dtype=np.float64)
    ends = starts + np.array([max(seg.duration_s, 0.0) for seg in plan.segments])
    at_start, at_end = plan.positions(starts), plan.positions(ends, "left")
    bad: list[str] = []
    for k, seg in enumerate(plan.segments):
        for what, claim, real in (
            ("q_from", seg.q_from, at_start[k]),
            ("q_to", seg.q_to, at_end[k]),
        ):
            qc = np.asarray(claim, dtype=np.float64).reshape(-1)
            if qc.shape != (4,) or float(np.max(np.abs(qc - real))) > ARRIVAL_TOL:
                bad.append(
                    f"segment {k + 1} ('{seg.label}') claims {what} = "
                    f"{np.round(qc, 6).tolist()}; its motion is at "
                    f"{np.round(real, 6).tolist()}"
                )
    return bad


def _station_stops(cell: Cell, stops: list[Stop]) -> list[tuple[int, str]]:
    """(index into stops, station) of each stop that is at a station with an allowance."""
    return [
        (k, name)
        for k, s in enumerate(stops)
        for name, st in cell.stations.items()
        if st.near and name in s.stations
    ]


def clearance_windows(cell: Cell, stops: list[Stop], end_s: float) -> Clearance:
    """The cell's clearance, relaxed to a station's allowance for its ``near`` fixtures from
    the moment the arm leaves the stop before it until it reaches the stop after it."""
    relaxed = []
    for k, name in _station_stops(cell, stops):
        st = cell.station(name)
        t0 = stops[k - 1].start_s + stops[k - 1].rest_s if k > 0 else -1.0
        t1 = stops[k + 1].start_s if k + 1 < len(stops) else end_s + 1.0
        relaxed += [(t0, t1, f, st.near_clearance_m) for f in st.near]
    return Clearance(cell.clearance_m, tuple(relaxed))


def recovery_checks(
    plan: Plan, cell: Cell, stops: list[Stop], end_s: float, rec: Recovery
) -> tuple[list[str], list[str], list[float]]:
    """Failures of a recovery move's route, the stations its stops are at, the rests there.

    The motion must start at ``rec.start`` at rest at t = 0, rest nowhere but at stations
    (via points are passed, not rested at), and end at ``rec.goal`` at rest; the plan's
    claimed arrivals must be where it stops.
    """
    bad: list[str] = []
    if plan.order:
        bad.append(f"a recovery move serves no order; plan.order is {' '.join(plan.order)}")
    first, last = stops[0], stops[-1]
    if first.start_s > CONTINUITY_TOL or float(np.max(np.abs(first.q - rec.start))) > ARRIVAL_TOL:
        bad.append(
            f"the recovery does not start at rest where the arm is "
            f"(q = {np.round(rec.start, 6).tolist()})"
        )
    if abs(last.start_s + last.rest_s - end_s) > CONTINUITY_TOL or rec.goal not in last.stations:
        bad.append(
            f"the recovery does not end at {rec.goal} at rest (the motion ends at {end_s:.6f} s)"
        )
    for s in stops[1:-1]:
        if not s.stations and s.rest_s > DWELL_TOL_S:
            bad.append(
                f"the arm stands still {s.rest_s:.3f} s from {s.start_s:.3f} s at "
                f"q = {np.round(s.q, 6).tolist()}, which is no station"
            )
    visited = [s.stations[0] if s.stations else "" for s in stops if s.stations]
    claimed_q = np.asarray(plan.arrivals[-1][1]) if plan.arrivals else None
    if claimed_q is None or float(np.max(np.abs(claimed_q - last.q))) > ARRIVAL_TOL:
        bad.append("plan.arrivals does not end where the motion stops")
    return bad, visited, [s.rest_s for s in stops if s.stations]


def recovery_clearance(cell: Cell, stops: list[Stop], rec: Recovery) -> Clearance:
    """The cell's clearance, relaxed for ``rec.near`` stations' fixtures until the motion's
    first stop after its start (the arm may begin as close to them as their allowance)."""
    t1 = stops[1].start_s if len(stops) > 1 else stops[0].start_s + stops[0].rest_s
    relaxed = [
        (-1.0, t1, f, cell.station(n).near_clearance_m)
        for n in rec.near
        for f in cell.station(n).near
    ]
    return Clearance(cell.clearance_m, tuple(relaxed))
