"""The independent plan verifier: it derives everything from the motion and the cell.

The plan's bookkeeping (its arrivals, cycle time, dwell labels, order) is never used to
decide anything; it is only compared with what the motion does. :func:`verify_plan`

1. checks the timeline is well-formed: finite numbers, segments back to back from t = 0,
   each move lasting as long as its law; the motion's end is derived from it;
2. evaluates the motion (``Plan.evaluate``) at the instants that hold every extremum of a
   piecewise-cubic law: both one-sided limits at every law breakpoint and segment boundary,
   and inside pieces where the velocity turns or crosses zero (see
   :func:`~conebot.planning.instants.sample_times`); only the cone acceleration, which has
   no closed form, is also sampled every ``dt ≤ 1 ms``;
   a non-finite value is reported;
3. checks at those instants every joint's position, velocity, acceleration and jerk limits
   (acceleration steps under a finite jerk bound are infinite jerk), the level cone from FK
   (not from the q4 formula; the pitch is affine along a straight move), the cone
   acceleration bound, and that q is continuous and the arm at rest at every segment
   boundary; the singularity margin [m] is proven on every move with a Lipschitz bound
   (:func:`~conebot.planning.instants.certified_margin`), not sampled;
4. derives the route from the motion: the arm's stops (where it stands still), which
   station each stop is at (joints, or the TCP position by FK), and how long it rests there;
   the cycle must start and end at home at rest, visit home → cone → the flavors in order →
   customer → home, and rest at each at least its ``dwell_s``;
5. compares the plan's claims (order, arrivals, cycle time, dwell labels) with what it derived,
   and the derived cycle time with the cell's ``max_cycle_s``.

Each failure is one line naming what is wrong, where and when.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from conebot.dynamics.feasibility import torque_check
from conebot.errors import OrderError
from conebot.model.kinematics import fk, tcp_velocity_acceleration
from conebot.planning.cell import Cell, parse_order, stations_at
from conebot.planning.contacts import SHAPES, Clearance, check_collisions
from conebot.planning.instants import certified_margin, sample_times
from conebot.planning.plan import Plan, VerificationReport, route
from conebot.trajectory.profile import Profile

VERIFY_DT_S = 1e-3
"""Grid step [s] for the one check with no closed form: the cone acceleration bound."""
LEVEL_TOL_RAD = 1e-9
ARRIVAL_TOL = 1e-9
"""A stop is at a station when its joints (or its TCP, by FK) are this close [rad, m]."""
LIMIT_RTOL = 1e-9
"""Relative slack on velocity/acceleration/jerk/cone bounds (round-off only)."""
CONTINUITY_TOL = 1e-9
REST_TOL = 1e-9
"""The arm is at rest when no joint moves faster than this [rad/s]."""
DWELL_TOL_S = 1e-9


@dataclass(frozen=True, slots=True)
class _Stop:
    """Where the motion stands still: a configuration, from when, for how long, and the
    stations of the cell it is at (:func:`~conebot.planning.cell.stations_at`)."""

    q: np.ndarray
    start_s: float
    rest_s: float
    stations: tuple[str, ...] = ()


def _ratio(values: np.ndarray, bounds: tuple[float, ...]) -> float:
    """Largest |value_j| / bound_j over samples and joints (0 where the bound is inf)."""
    if not any(math.isfinite(b) for b in bounds) or values.size == 0:
        return 0.0
    peak = np.max(np.abs(values), axis=0)
    return max(
        (float(p) / b if math.isfinite(b) else 0.0) for p, b in zip(peak, bounds, strict=True)
    )


def _timeline(plan: Plan) -> tuple[list[str], float]:
    """Structural failures of the timeline, and the end of the motion it defines [s]."""
    bad: list[str] = []
    if not plan.segments:
        return ["the plan has no segments"], math.nan
    t = 0.0
    for k, seg in enumerate(plan.segments):
        name = f"segment {k + 1} ('{seg.label}')"
        numbers: list[ArrayLike] = [(seg.start_s, seg.duration_s), np.ravel(seg.q_from),
                                    np.ravel(seg.q_to)]  # fmt: skip
        if seg.move is not None:
            p = seg.move.profile
            numbers += [np.ravel(x) for x in (seg.move.q_from, seg.move.q_to, p.t, p.p, p.v,
                                              p.a, p.j)]  # fmt: skip
        if not np.all(np.isfinite(np.concatenate(numbers, dtype=np.float64))):
            bad.append(f"{name} holds a non-finite number (NaN or inf)")
            return bad, math.nan
        if seg.move is not None and not _well_formed(seg.move.profile):
            bad.append(f"{name}'s law is malformed (breakpoints not rising from 0, or the "
                       "pieces' lists of unequal lengths)")  # fmt: skip
            return bad, math.nan
        if seg.duration_s < 0:
            bad.append(f"{name} lasts {seg.duration_s:.9g} s (negative)")
        if abs(seg.start_s - t) > CONTINUITY_TOL:
            bad.append(f"{name} starts at {seg.start_s:.9f} s, but the one before ends at "
                       f"{t:.9f} s (a gap or an overlap in the timeline)")  # fmt: skip
        if seg.move is not None and abs(seg.move.duration - seg.duration_s) > CONTINUITY_TOL:
            bad.append(f"{name} lasts {seg.duration_s:.9f} s but its move takes "
                       f"{seg.move.duration:.9f} s")  # fmt: skip
        t = seg.start_s + max(seg.duration_s, 0.0)
    return bad, t


def _well_formed(p: Profile) -> bool:
    """K ≥ 1 pieces: K + 1 breakpoints from 0, non-decreasing, and K + 1 p, v, a, K j."""
    k = len(p.j)
    return (k >= 1 and len(p.t) == len(p.p) == len(p.v) == len(p.a) == k + 1 and p.t[0] == 0.0
            and all(a <= b for a, b in itertools.pairwise(p.t)))  # fmt: skip


def _stops(plan: Plan, cell: Cell, t: np.ndarray, q: np.ndarray, qd: np.ndarray, end_s: float
           ) -> list[_Stop]:  # fmt: skip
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
        still.append(float(np.max(np.abs(qd[lo:hi]))) <= REST_TOL
                     and float(np.max(np.ptp(q[lo:hi], axis=0))) <= ARRIVAL_TOL)  # fmt: skip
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
    return [_Stop(q_at[k], bounds[i], bounds[j] - bounds[i], at_st[k])
            for k, (i, j) in enumerate(runs)]  # fmt: skip


def _route_checks(plan: Plan, cell: Cell, stops: list[_Stop], end_s: float
                  ) -> tuple[list[str], list[str], list[float]]:  # fmt: skip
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
    at: list[_Stop] = []
    for s in stops:
        hits = s.stations
        if not hits:
            if s.rest_s > DWELL_TOL_S:
                bad.append(f"the arm stands still {s.rest_s:.3f} s from {s.start_s:.3f} s at "
                           f"q = {np.round(s.q, 6).tolist()}, which is no station")  # fmt: skip
            continue  # a via point
        i = len(visited)
        want = expected[i] if i < len(expected) else None
        visited.append(want if want in hits else hits[0])
        rests.append(s.rest_s)
        at.append(s)
    if visited != list(expected):
        bad.append(f"the motion visits {' → '.join(visited) or 'no station'}, but order "
                   f"{' '.join(plan.order)} needs {' → '.join(expected)}")  # fmt: skip
    if not stops or stops[0].start_s > CONTINUITY_TOL or "home" not in stops[0].stations:
        bad.append("the cycle does not start at home at rest")
    last = stops[-1] if stops else None
    if last is None or abs(last.start_s + last.rest_s - end_s) > CONTINUITY_TOL or (
            "home" not in last.stations):  # fmt: skip
        bad.append(f"the cycle does not end at home at rest (the motion ends at {end_s:.6f} s)")
    for i, (name, rest) in enumerate(zip(visited, rests, strict=True)):
        if i < len(need) and name == expected[i] and rest < need[i] - DWELL_TOL_S:
            bad.append(f"the arm rests {rest:.6f} s at {name} (stop {i + 1}); the cell's "
                       f"dwell_s there adds up to {need[i]:g} s")  # fmt: skip
    # the plan's claims, compared with what the motion does
    arrivals = [(n, qc) for k, (n, qc) in enumerate(plan.arrivals)
                if k == 0 or n != plan.arrivals[k - 1][0]]  # fmt: skip
    claimed = [n for n, _ in arrivals]
    if claimed != visited:
        bad.append(f"plan.arrivals claims {' → '.join(claimed)}; the motion visits "
                   f"{' → '.join(visited)}")  # fmt: skip
    else:
        for (n, qc), s in zip(arrivals, at, strict=True):
            if float(np.max(np.abs(np.asarray(qc) - s.q))) > ARRIVAL_TOL:
                bad.append(f"plan.arrivals claims the arm reaches {n} at "
                           f"{np.round(qc, 6).tolist()}; it stops at {np.round(s.q, 6).tolist()}")
    dwells = [seg for seg in plan.segments if seg.kind == "dwell"]
    dwelt = stations_at(cell, np.array([np.asarray(seg.q_from, dtype=np.float64).reshape(4)
                                        for seg in dwells]), ARRIVAL_TOL)  # fmt: skip
    for seg, here in zip(dwells, dwelt, strict=True):
        if seg.origin in cell.stations:
            if seg.origin not in here:
                bad.append(f"the dwell '{seg.label}' is not at station {seg.origin}")
        else:
            bad.append(f"the dwell '{seg.label}' names no station of the cell ({seg.origin!r})")
    return bad, visited, rests


def _station_stops(cell: Cell, stops: list[_Stop]) -> list[tuple[int, str]]:
    """(index into stops, station) of each stop that is at a station with an allowance."""
    return [(k, name) for k, s in enumerate(stops) for name, st in cell.stations.items()
            if st.near and name in s.stations]  # fmt: skip


def _clearance(cell: Cell, stops: list[_Stop], end_s: float) -> Clearance:
    """The cell's clearance, relaxed to a station's allowance for its ``near`` fixtures from
    the moment the arm leaves the stop before it until it reaches the stop after it."""
    relaxed = []
    for k, name in _station_stops(cell, stops):
        st = cell.station(name)
        t0 = stops[k - 1].start_s + stops[k - 1].rest_s if k > 0 else -1.0
        t1 = stops[k + 1].start_s if k + 1 < len(stops) else end_s + 1.0
        relaxed += [(t0, t1, f, st.near_clearance_m) for f in st.near]
    return Clearance(cell.clearance_m, tuple(relaxed))


def _label_at(plan: Plan, t: float) -> str:
    return plan.segments[int(plan.segment_index(t))].label


def _failed(failures: list[str], end_s: float) -> VerificationReport:
    nan = math.nan
    return VerificationReport(False, tuple(failures), 0, False, nan, nan, nan, nan, nan, nan,
                              {"timeline_ok": False}, cycle_time_s=end_s)  # fmt: skip


def verify_plan(plan: Plan, cell: Cell, dt: float = VERIFY_DT_S) -> VerificationReport:
    """Check a plan against the cell, deriving everything from its motion (see the module
    docstring for the list); never raises for a bad plan, it reports.

    Example:
        >>> from conebot.config import default_cell
        >>> from conebot.planning import plan_order
        >>> cell = default_cell()
        >>> verify_plan(plan_order(["mango"], cell), cell).route
        ('home', 'cone', 'mango', 'customer', 'home')
    """
    structural, end_s = _timeline(plan)
    if not math.isfinite(end_s):
        return _failed(structural, end_s)
    failures = list(structural)
    checks: dict[str, bool] = {"timeline_ok": not structural}
    t_all, t_edge = sample_times(plan, None)
    q, qd, qdd, qddd = plan.evaluate(t_all)
    ql, qdl, qddl, qdddl = plan.evaluate(t_edge, "left")
    qr, qdr, qddr, _ = plan.evaluate(t_edge)
    for arr, tt in ((q, t_all), (ql, t_edge), (qd, t_all), (qdd, t_all), (qddl, t_edge)):
        bad = ~np.all(np.isfinite(arr), axis=-1)
        if bad.any():
            k = int(plan.segment_index(tt[np.argmax(bad)]))
            return _failed([*failures, f"the motion is not finite at t = {tt[np.argmax(bad)]:.6f} "
                            f"s (segment '{plan.segments[k].label}')"], end_s)  # fmt: skip
    Q, QD, QDD = np.vstack([q, ql]), np.vstack([qd, qdl]), np.vstack([qdd, qddl])
    lim = cell.arm.limits
    lo, hi = np.asarray(lim.position_min), np.asarray(lim.position_max)
    pos_ok = bool(np.all((Q >= lo - 1e-12) & (Q <= hi + 1e-12)))
    if not pos_ok:
        j = int(np.argmax(np.max(np.maximum(lo - Q, Q - hi), axis=0)))
        failures.append(f"joint {j + 1} leaves its position limits")
    ratios = {"velocity": _ratio(QD, lim.velocity), "acceleration": _ratio(QDD, lim.acceleration),
              "jerk": _ratio(np.vstack([qddd, qdddl]), lim.jerk)}  # fmt: skip
    step = np.abs(qddr - qddl)  # acceleration steps (bang-bang, trapezoid) are infinite jerk
    for j in range(4):
        if math.isfinite(lim.jerk[j]) and np.max(step[:, j]) > 1e-6 * lim.acceleration[j]:
            ratios["jerk"] = math.inf
    for name, r in ratios.items():
        checks[f"{name}_ok"] = r <= 1.0 + LIMIT_RTOL
        if not checks[f"{name}_ok"]:
            failures.append(
                f"{name} limit exceeded: largest |{name}| / limit = {r:.9g}"
                + (" (acceleration steps under a finite jerk limit)" if math.isinf(r) else "")
            )
    limits_ok = pos_ok and all(checks[f"{k}_ok"] for k in ratios)

    T_fk = fk(cell.arm, Q)
    level = np.abs(np.arcsin(np.clip(T_fk[:, 2, 0], -1.0, 1.0)))  # x4's elevation
    level = np.where(T_fk[:, 2, 1] < 0, np.pi - level, level)  # x4 pointing upside down
    level_max = float(np.max(level))
    checks["level_ok"] = level_max <= LEVEL_TOL_RAD
    if not checks["level_ok"]:
        failures.append(f"the cone tips: largest link-4 pitch {level_max:.3g} rad > "
                        f"{LEVEL_TOL_RAD:g}")  # fmt: skip
    margin, margin_ok = certified_margin(cell, plan, t_all, q)
    checks["singularity_ok"] = margin_ok
    if not checks["singularity_ok"]:
        failures.append(f"singularity margin {margin:.6g} m < required "
                        f"{cell.singularity_margin_m:g} m")  # fmt: skip

    jumps = np.max(np.abs(qr - ql), axis=1) > CONTINUITY_TOL
    moving = np.maximum(np.max(np.abs(qdr), axis=1), np.max(np.abs(qdl), axis=1)) > REST_TOL
    boundaries = np.array([s.start_s for s in plan.segments] + [end_s])
    at_boundary = np.isin(t_edge, boundaries) | np.isclose(t_edge[:, None], boundaries).any(1)
    for e in np.flatnonzero(jumps):
        failures.append(f"q jumps at {t_edge[e]:.6f} s")
    for e in np.flatnonzero(moving & at_boundary):
        failures.append(f"the arm is not at rest at the segment boundary {t_edge[e]:.6f} s")
    checks["continuity_ok"] = not (jumps.any() or (moving & at_boundary).any())

    stops = _stops(plan, cell, t_all, q, qd, end_s)
    route_bad, visited, rests = _route_checks(plan, cell, stops, end_s)
    failures += route_bad
    checks["route_ok"] = not route_bad

    clearance = _clearance(cell, stops, end_s)
    contacts = check_collisions(plan, cell, (), clearance)
    for c in contacts.intervals:
        need = ("no contact" if c.obstacle in SHAPES else
                f"clearance {clearance.at(c.obstacle, c.start_s):g} m")  # fmt: skip
        what = "is inside" if c.min_distance_m < 0 else "comes within"
        failures.append(f"{c.link} {what} {c.obstacle} ({c.min_distance_m:.4g} m, {need}) from "
                        f"{c.start_s:.3f} s to {c.end_s:.3f} s ('{_label_at(plan, c.start_s)}')")
    checks["clearance_ok"] = contacts.collision_free

    cone = math.nan
    if cell.cone_accel_max_mps2 is not None:  # no closed form: the exact instants + a dt grid
        t_cone = sample_times(plan, dt)[0]
        qc, qdc, qddc, _ = plan.evaluate(t_cone)
        acc = tcp_velocity_acceleration(cell.arm, np.vstack([qc, ql]), np.vstack([qdc, qdl]),
                                        np.vstack([qddc, qddl]))[1]  # fmt: skip
        cone = float(np.sqrt(np.max(np.einsum("ij,ij->i", acc, acc))))
        checks["cone_accel_ok"] = cone <= cell.cone_accel_max_mps2 * (1 + LIMIT_RTOL)
        if not checks["cone_accel_ok"]:
            failures.append(f"cone acceleration {cone:.9g} m/s² > limit "
                            f"{cell.cone_accel_max_mps2:.9g} m/s²")  # fmt: skip
    torque_ratio: tuple[float, ...] = ()
    slowdowns: tuple[float, ...] = ()
    if cell.arm.dynamics is not None:  # issue 13: motor torques with the growing payload
        torque = torque_check(plan, cell.arm)
        checks["torque_ok"] = torque.ok
        failures += [f"motor torque exceeded: {v}" for v in torque.violations]
        torque_ratio, slowdowns = torque.peak_ratio, torque.slowdowns
    checks["cycle_time_ok"] = end_s <= cell.max_cycle_s
    if not checks["cycle_time_ok"]:
        failures.append(f"cycle time {end_s:.3f} s > max_cycle_s {cell.max_cycle_s:g} s")
    checks["claims_ok"] = abs(plan.cycle_time_s - end_s) <= CONTINUITY_TOL
    if not checks["claims_ok"]:
        failures.append(f"the plan claims a cycle of {plan.cycle_time_s:.6f} s; its motion "
                        f"lasts {end_s:.6f} s")  # fmt: skip
    return VerificationReport(
        ok=not failures,
        failures=tuple(failures),
        samples=len(t_all) + len(t_edge),
        limits_ok=limits_ok,
        level_error_max_rad=level_max,
        min_singularity_margin_m=margin,
        max_cone_accel_mps2=cone,
        max_velocity_ratio=ratios["velocity"],
        max_acceleration_ratio=ratios["acceleration"],
        max_jerk_ratio=ratios["jerk"],
        checks=checks,
        route=tuple(visited),
        dwells_s=tuple(rests),
        cycle_time_s=end_s,
        min_clearance_m=contacts.min_distance_m,
        clearance_pair=contacts.min_distance_pair,
        clearance_t_s=contacts.min_distance_t_s,
        contacts=tuple((c.start_s, c.end_s, c.link, c.obstacle, c.min_distance_m)
                       for c in contacts.intervals),
        peak_torque_ratio=torque_ratio,
        torque_slowdowns=slowdowns,
    )
