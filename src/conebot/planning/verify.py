"""The independent plan verifier: it derives everything from the motion and the cell.

The plan's bookkeeping (arrivals, cycle time, dwell labels, order, each segment's ``q_from`` and
``q_to``) never decides anything; it is only compared with what the motion does.
:func:`verify_plan` checks the timeline, evaluates the motion at the instants that hold every
extremum of a piecewise-cubic law (:func:`~conebot.planning.critical_times.sample_times`; the
cone acceleration also every ≤ 1 ms), checks the limits, the level cone from FK, continuity,
the singularity margin proven on every move
(:func:`~conebot.planning.margin_proof.certified_margin`), derives the route and the rests
from the motion, checks the clearance in continuous time and the people sensor's range
(:func:`~conebot.planning.sensing.sensing_check`), and compares the plan's claims with what it
derived. Each failure is one line naming what is wrong, where and when. In full:
docs/planning.md, "The verifier".
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.collision.clearance import Clearance
from conebot.collision.contacts import ContactReport, check_collisions
from conebot.collision.pairs import SHAPES
from conebot.dynamics.feasibility import torque_check
from conebot.model.cell import Cell
from conebot.model.kinematics import fk, tcp_velocity_acceleration
from conebot.planning.critical_times import sample_times
from conebot.planning.margin_proof import certified_margin
from conebot.planning.sensing import sensing_check
from conebot.planning.stops import (
    ARRIVAL_TOL,
    CONTINUITY_TOL,
    DWELL_TOL_S,
    REST_TOL,
    Recovery,
    Stop,
    claim_checks,
    clearance_windows,
    derive_stops,
    recovery_checks,
    recovery_clearance,
    route_checks,
)
from conebot.trajectory.plan import Plan, VerificationReport, scoped, shared_work
from conebot.trajectory.profile import Profile

VERIFY_DT_S = 1e-3
"""Grid step [s] for the one check with no closed form: the cone acceleration bound."""
LEVEL_TOL_RAD = 1e-9
LIMIT_RTOL = 1e-9
"""Relative slack on velocity/acceleration/jerk/cone bounds (round-off only)."""
__all__ = [
    "ARRIVAL_TOL",
    "CONTINUITY_TOL",
    "DWELL_TOL_S",
    "LEVEL_TOL_RAD",
    "LIMIT_RTOL",
    "REST_TOL",
    "VERIFY_DT_S",
    "Recovery",
    "verify_plan",
]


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
        numbers: list[ArrayLike] = [
            (seg.start_s, seg.duration_s),
            np.ravel(seg.q_from),
            np.ravel(seg.q_to),
        ]
        if seg.move is not None:
            p = seg.move.profile
            numbers += [
                np.ravel(x) for x in (seg.move.q_from, seg.move.q_to, p.t, p.p, p.v, p.a, p.j)
            ]
        if not np.all(np.isfinite(np.concatenate(numbers, dtype=np.float64))):
            bad.append(f"{name} holds a non-finite number (NaN or inf)")
            return bad, math.nan
        if seg.move is not None and not _well_formed(seg.move.profile):
            bad.append(
                f"{name}'s law is malformed (breakpoints not rising from 0, or the "
                "pieces' lists of unequal lengths)"
            )
            return bad, math.nan
        if seg.duration_s < 0:
            bad.append(f"{name} lasts {seg.duration_s:.9g} s (negative)")
        if abs(seg.start_s - t) > CONTINUITY_TOL:
            bad.append(
                f"{name} starts at {seg.start_s:.9f} s, but the one before ends at "
                f"{t:.9f} s (a gap or an overlap in the timeline)"
            )
        if seg.move is not None and abs(seg.move.duration - seg.duration_s) > CONTINUITY_TOL:
            bad.append(
                f"{name} lasts {seg.duration_s:.9f} s but its move takes {seg.move.duration:.9f} s"
            )
        t = seg.start_s + max(seg.duration_s, 0.0)
    return bad, t


def _well_formed(p: Profile) -> bool:
    """K ≥ 1 pieces: K + 1 breakpoints from 0, non-decreasing, and K + 1 p, v, a, K j."""
    k = len(p.j)
    return (
        k >= 1
        and len(p.t) == len(p.p) == len(p.v) == len(p.a) == k + 1
        and p.t[0] == 0.0
        and all(a <= b for a, b in itertools.pairwise(p.t))
    )


def _pitch(cell: Cell, q: np.ndarray) -> float:
    """|Pitch| of link 4 at q [rad] (the level check's measure)."""
    T = fk(cell.arm, np.asarray(q, dtype=np.float64).reshape(1, 4))[0]
    up = float(np.abs(np.arcsin(np.clip(T[2, 0], -1.0, 1.0))))
    return math.pi - up if T[2, 1] < 0 else up


def _label_at(plan: Plan, t: float) -> str:
    return plan.segments[int(plan.segment_index(t))].label


def _failed(failures: list[str], end_s: float) -> VerificationReport:
    nan = math.nan
    return VerificationReport(
        False,
        tuple(failures),
        0,
        False,
        nan,
        nan,
        nan,
        nan,
        nan,
        nan,
        {"timeline_ok": False},
        cycle_time_s=end_s,
    )


def verify_plan(
    plan: Plan, cell: Cell, dt: float = VERIFY_DT_S, *, recovery: Recovery | None = None
) -> VerificationReport:
    """Check a plan against the cell, deriving everything from its motion (see the module
    docstring for the list); never raises for a bad plan, it reports.

    With ``recovery`` the plan is a recovery move, not an order's cycle: its route must start
    at ``recovery.start`` and end at ``recovery.goal`` at rest
    (:func:`~conebot.planning.stops.recovery_checks`); the cone may be as far from level as it
    is at the start, never farther; the torques are those with ``recovery.payload_kg`` held;
    the cell's ``max_cycle_s`` does not apply. Every other check is the same.

    Example:
        >>> from conebot.config import default_cell
        >>> from conebot.planning import plan_order
        >>> cell = default_cell()
        >>> verify_plan(plan_order(["mango"], cell), cell).route
        ('home', 'cone', 'mango', 'customer', 'home')
    """
    with shared_work():  # the plan's piece table once, not on each of ~15 evaluations;
        # the contact check once where the planner looked at it first (clearance_contacts)
        return _verify(plan, cell, dt, recovery)


def clearance_contacts(plan: Plan, cell: Cell) -> tuple[tuple[float, float, str, str, float], ...]:
    """The report's ``contacts`` alone — the clearance check exactly as :func:`verify_plan`
    makes it (the stops derived from the motion, their allowances, the continuous check),
    without the other checks: the planner's first look at a plan that may need detours.
    A malformed plan has none here (verify_plan is what says how it is malformed)."""
    with shared_work():
        end_s = scoped(plan.segments, None, "timeline", lambda: _timeline(plan))[1]
        if not math.isfinite(end_s):
            return ()  # malformed: verify_plan says how
        t_all, _, (q, qd, _, _) = _motion(plan)
        stops = _stops(plan, cell, t_all, q, qd, end_s)
        contacts = _contacts(plan, cell, clearance_windows(cell, stops, end_s))
    return tuple(
        (c.start_s, c.end_s, c.link, c.obstacle, c.min_distance_m) for c in contacts.intervals
    )


def _motion(plan: Plan) -> tuple[FloatArray, FloatArray, tuple[FloatArray, ...]]:
    """The instants to check, the boundaries, and q, q̇, q̈, q⃛ at the instants (once per plan
    inside a :func:`~conebot.trajectory.plan.shared_work` block; read, never written)."""

    def make() -> tuple[FloatArray, FloatArray, tuple[FloatArray, ...]]:
        t_all, t_edge = sample_times(plan, None)
        return t_all, t_edge, plan.evaluate(t_all)

    return scoped(plan.segments, None, "motion", make)


def _stops(
    plan: Plan, cell: Cell, t: FloatArray, q: FloatArray, qd: FloatArray, end_s: float
) -> list[Stop]:
    """:func:`~conebot.planning.stops.derive_stops`, once per plan and cell (as _motion)."""
    return scoped(
        plan.segments, cell, ("stops", end_s), lambda: derive_stops(plan, cell, t, q, qd, end_s)
    )


def _contacts(plan: Plan, cell: Cell, clearance: Clearance) -> ContactReport:
    """The continuous contact check against fixtures at ``clearance``, once per plan, cell
    and clearance inside a :func:`~conebot.trajectory.plan.shared_work` block."""
    return scoped(
        plan.segments,
        cell,
        ("contacts", clearance),
        lambda: check_collisions(plan, cell, (), clearance),
    )


def _verify(plan: Plan, cell: Cell, dt: float, recovery: Recovery | None) -> VerificationReport:
    structural, end_s = scoped(plan.segments, None, "timeline", lambda: _timeline(plan))
    if not math.isfinite(end_s):
        return _failed(structural, end_s)
    failures = list(structural)
    checks: dict[str, bool] = {"timeline_ok": not structural}
    t_all, t_edge, (q, qd, qdd, qddd) = _motion(plan)
    ql, qdl, qddl, qdddl = plan.evaluate(t_edge, "left")
    qr, qdr, qddr, _ = plan.evaluate(t_edge)
    for arr, tt in ((q, t_all), (ql, t_edge), (qd, t_all), (qdd, t_all), (qddl, t_edge)):
        bad = ~np.all(np.isfinite(arr), axis=-1)
        if bad.any():
            k = int(plan.segment_index(tt[np.argmax(bad)]))
            return _failed(
                [
                    *failures,
                    f"the motion is not finite at t = {tt[np.argmax(bad)]:.6f} "
                    f"s (segment '{plan.segments[k].label}')",
                ],
                end_s,
            )
    Q, QD, QDD = np.vstack([q, ql]), np.vstack([qd, qdl]), np.vstack([qdd, qddl])
    lim = cell.arm.limits
    lo, hi = np.asarray(lim.position_min), np.asarray(lim.position_max)
    pos_ok = bool(np.all((Q >= lo - 1e-12) & (Q <= hi + 1e-12)))
    if not pos_ok:
        j = int(np.argmax(np.max(np.maximum(lo - Q, Q - hi), axis=0)))
        failures.append(f"joint {j + 1} leaves its position limits")
    ratios = {
        "velocity": _ratio(QD, lim.velocity),
        "acceleration": _ratio(QDD, lim.acceleration),
        "jerk": _ratio(np.vstack([qddd, qdddl]), lim.jerk),
    }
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
    level_tol = (
        LEVEL_TOL_RAD
        if recovery is None
        else max(LEVEL_TOL_RAD, _pitch(cell, recovery.start) + LEVEL_TOL_RAD)
    )
    checks["level_ok"] = level_max <= level_tol
    if not checks["level_ok"]:
        failures.append(f"the cone tips: largest link-4 pitch {level_max:.3g} rad > {level_tol:g}")
    margin, margin_ok = certified_margin(cell, plan, t_all, q)
    checks["singularity_ok"] = margin_ok
    if not checks["singularity_ok"]:
        failures.append(
            f"singularity margin {margin:.6g} m < required {cell.singularity_margin_m:g} m"
        )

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
    if recovery is None:
        route_bad, visited, rests = route_checks(plan, cell, stops, end_s)
        clearance = clearance_windows(cell, stops, end_s)
    else:
        route_bad, visited, rests = recovery_checks(plan, cell, stops, end_s, recovery)
        clearance = recovery_clearance(cell, stops, recovery)
    route_bad += claim_checks(plan)  # what the segments say of their ends
    failures += route_bad
    checks["route_ok"] = not route_bad

    contacts = _contacts(plan, cell, clearance)
    for c in contacts.intervals:
        need = (
            "no contact"
            if c.obstacle in SHAPES
            else f"clearance {clearance.at(c.obstacle, c.start_s):g} m"
        )
        what = "is inside" if c.min_distance_m < 0 else "comes within"
        failures.append(
            f"{c.link} {what} {c.obstacle} ({c.min_distance_m:.4g} m, {need}) from "
            f"{c.start_s:.3f} s to {c.end_s:.3f} s ('{_label_at(plan, c.start_s)}')"
        )
    checks["clearance_ok"] = contacts.collision_free

    cone = math.nan
    if cell.cone_accel_max_mps2 is not None:  # no closed form: the exact instants + a dt grid
        t_cone = sample_times(plan, dt)[0]
        qc, qdc, qddc, _ = plan.evaluate(t_cone)
        acc = tcp_velocity_acceleration(
            cell.arm, np.vstack([qc, ql]), np.vstack([qdc, qdl]), np.vstack([qddc, qddl])
        )[1]
        cone = float(np.sqrt(np.max(np.einsum("ij,ij->i", acc, acc))))
        checks["cone_accel_ok"] = cone <= cell.cone_accel_max_mps2 * (1 + LIMIT_RTOL)
        if not checks["cone_accel_ok"]:
            failures.append(
                f"cone acceleration {cone:.9g} m/s² > limit {cell.cone_accel_max_mps2:.9g} m/s²"
            )
    torque_ratio: tuple[float, ...] = ()
    slowdowns: tuple[float, ...] = ()
    if cell.arm.dynamics is not None:  # issue 13: motor torques with the growing payload
        torque = torque_check(
            plan, cell.arm, payload_kg=None if recovery is None else recovery.payload_kg
        )
        checks["torque_ok"] = torque.ok
        failures += [f"motor torque exceeded: {v}" for v in torque.violations]
        torque_ratio, slowdowns = torque.peak_ratio, torque.slowdowns
    sensing = sensing_check(plan, cell)  # issue 27: the tracker sees far enough on every move
    checks["sensing_range_ok"] = sensing.ok
    failures += sensing.failures
    if recovery is None:
        checks["cycle_time_ok"] = end_s <= cell.max_cycle_s
    if not checks.get("cycle_time_ok", True):
        failures.append(f"cycle time {end_s:.3f} s > max_cycle_s {cell.max_cycle_s:g} s")
    checks["claims_ok"] = abs(plan.cycle_time_s - end_s) <= CONTINUITY_TOL
    if not checks["claims_ok"]:
        failures.append(
            f"the plan claims a cycle of {plan.cycle_time_s:.6f} s; its motion lasts {end_s:.6f} s"
        )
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
        contacts=tuple(
            (c.start_s, c.end_s, c.link, c.obstacle, c.min_distance_m) for c in contacts.intervals
        ),
        peak_torque_ratio=torque_ratio,
        torque_slowdowns=slowdowns,
        max_protective_m=sensing.protective_max_m,
        sensing_need_m=sensing.need_max_m,
        sensing_need_at=sensing.at,
    )
