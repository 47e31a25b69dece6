"""The independent plan verifier: re-checks a plan from samples, trusting none of its numbers.

:func:`verify_plan` samples the plan at ``dt ≤ 1 ms`` plus every law breakpoint and segment
boundary (for piecewise-polynomial laws the extrema of velocity and acceleration lie at those
instants or inside pieces where the derivative vanishes — the breakpoints include both), then
checks from those samples alone:

* every joint's position, velocity, acceleration and jerk limits — jerk including the
  instantaneous acceleration steps of bang-bang and trapezoid laws, which are infinite jerk;
* the level cone, from forward kinematics (the vertical component of link 4's axis), not
  from the q4 formula: ≤ ``LEVEL_TOL_RAD``;
* the singularity margin (metres, :mod:`conebot.model.singularity`);
* continuity of q and q̇ across every segment boundary;
* arrival at every station to ``ARRIVAL_TOL`` (joints, or the TCP position by FK);
* the cone acceleration bound, from second-order FK;
* the cycle-time limit.
"""

from __future__ import annotations

import math

import numpy as np

from conebot.model.kinematics import fk, tcp_velocity_acceleration
from conebot.model.singularity import singularity_margin
from conebot.planning.cell import Cell
from conebot.planning.plan import Plan, Segment, VerificationReport

VERIFY_DT_S = 1e-3
LEVEL_TOL_RAD = 1e-9
ARRIVAL_TOL = 1e-9
LIMIT_RTOL = 1e-9
"""Relative slack on velocity/acceleration/jerk/cone bounds (round-off only)."""
CONTINUITY_TOL = 1e-9


def _ratio(values: np.ndarray, bounds: tuple[float, ...]) -> float:
    """Largest |value_j| / bound_j over samples and joints (0 where the bound is inf)."""
    if not any(math.isfinite(b) for b in bounds) or values.size == 0:
        return 0.0
    peak = np.maximum(np.max(values, axis=0), -np.min(values, axis=0))
    return max(
        (float(p) / b if math.isfinite(b) else 0.0) for p, b in zip(peak, bounds, strict=True)
    )


def verify_plan(plan: Plan, cell: Cell, dt: float = VERIFY_DT_S) -> VerificationReport:
    """Check a plan against the cell (see the module docstring for the list of checks)."""
    arm = cell.arm
    lim = arm.limits
    T = plan.cycle_time_s
    eps = 1e-9
    # every move densely (≤ dt) plus its breakpoints and their left limits; a dwell holds
    # one configuration, so its two ends suffice
    parts = [np.array([0.0, T])]
    for seg in plan.segments:
        a, b = seg.start_s, seg.start_s + seg.duration_s
        if seg.move is None:
            parts.append(np.array([a, b]))
            continue
        n = max(math.ceil(seg.duration_s / dt), 1)
        bp = a + np.asarray(seg.move.profile.t)
        parts += [np.linspace(a, b, n + 1), bp, np.clip(bp - eps, a, b)]
    t_all = np.unique(np.concatenate(parts))
    q, qd, qdd, qddd = plan.evaluate(t_all)
    failures: list[str] = []
    checks: dict[str, bool] = {}

    lo, hi = np.asarray(lim.position_min), np.asarray(lim.position_max)
    pos_ok = bool(np.all((q >= lo - 1e-12) & (q <= hi + 1e-12)))
    if not pos_ok:
        j = int(np.argmax(np.max(np.maximum(lo - q, q - hi), axis=0)))
        failures.append(f"joint {j + 1} leaves its position limits")
    v_ratio = _ratio(qd, lim.velocity)
    a_ratio = _ratio(qdd, lim.acceleration)
    j_ratio = _ratio(qddd, lim.jerk)
    # acceleration steps (bang-bang, trapezoid) are infinite jerk
    bp = plan.breakpoints
    _, _, a_left, _ = plan.evaluate(np.clip(bp - eps, 0.0, T))
    _, _, a_right, _ = plan.evaluate(bp)
    a_left = np.where((bp - eps < 0)[:, None], 0.0, a_left)
    a_right = np.where((bp >= T)[:, None], 0.0, a_right)
    step = np.abs(a_right - a_left)
    for jj in range(4):
        if math.isfinite(lim.jerk[jj]) and np.max(step[:, jj]) > 1e-6 * lim.acceleration[jj]:
            j_ratio = math.inf
    for name, r in (("velocity", v_ratio), ("acceleration", a_ratio), ("jerk", j_ratio)):
        ok = r <= 1.0 + LIMIT_RTOL
        checks[f"{name}_ok"] = ok
        if not ok:
            failures.append(
                f"{name} limit exceeded: largest |{name}| / limit = {r:.6g}"
                + (" (acceleration steps under a finite jerk limit)" if math.isinf(r) else "")
            )
    limits_ok = pos_ok and all(checks[k] for k in ("velocity_ok", "acceleration_ok", "jerk_ok"))

    T_fk = fk(arm, q)
    level = np.abs(np.arcsin(np.clip(T_fk[:, 2, 0], -1.0, 1.0)))  # x4's elevation
    level = np.where(T_fk[:, 2, 1] < 0, np.pi - level, level)  # x4 pointing upside down
    level_max = float(np.max(level))
    checks["level_ok"] = level_max <= LEVEL_TOL_RAD
    if not checks["level_ok"]:
        failures.append(
            f"the cone tips: largest link-4 pitch {level_max:.3g} rad > {LEVEL_TOL_RAD:g}"
        )

    margin = float(np.min(singularity_margin(arm, q[:, :3])))
    checks["singularity_ok"] = margin >= cell.singularity_margin_m - 1e-12
    if not checks["singularity_ok"]:
        failures.append(
            f"singularity margin {margin:.4g} m < required {cell.singularity_margin_m:g} m"
        )

    cont = True
    pairs = list(zip(plan.segments[:-1], plan.segments[1:], strict=True))
    seg_a: Segment
    seg_b: Segment
    if pairs:
        ends = np.array([a.start_s + a.duration_s for a, _ in pairs])
        starts_next = np.array([b.start_s for _, b in pairs])
        left = np.maximum(ends - eps, [a.start_s for a, _ in pairs])
        ql, qdl, _, _ = plan.evaluate(left)
        qr, qdr, _, _ = plan.evaluate(starts_next)
        for k, (seg_a, seg_b) in enumerate(pairs):
            if abs(ends[k] - seg_b.start_s) > CONTINUITY_TOL:
                cont = False
                failures.append(f"gap in the timeline at {ends[k]:.6f} s")
            if (
                np.max(np.abs(seg_a.q_to - seg_b.q_from)) > CONTINUITY_TOL
                or np.max(np.abs(ql[k] - qr[k])) > 1e-6
            ):
                cont = False
                failures.append(f"q jumps at {seg_b.start_s:.6f} s ({seg_a.label} → {seg_b.label})")
            if np.max(np.abs(qdr[k])) > 1e-9 or np.max(np.abs(qdl[k])) > 1e-6:
                cont = False
                failures.append(f"the arm is not at rest at {seg_b.start_s:.6f} s")
    checks["continuity_ok"] = cont

    arr_ok = True
    for name, qa_ in plan.arrivals:
        st = cell.station(name)
        if st.position is not None:
            err = float(np.linalg.norm(fk(arm, qa_)[:3, 3] - st.position))
        else:
            err = float(np.max(np.abs(qa_ - st.options[0])))
        if err > ARRIVAL_TOL:
            arr_ok = False
            failures.append(f"arrival at {name} misses by {err:.3g}")
    # dwells sit exactly at their station
    for seg in plan.segments:
        if seg.kind == "dwell":
            st = cell.station(seg.origin)
            if not any(np.max(np.abs(seg.q_from - o)) <= ARRIVAL_TOL for o in st.options):
                arr_ok = False
                failures.append(f"the dwell '{seg.label}' is not at station {seg.origin}")
    checks["arrivals_ok"] = arr_ok

    cone = math.nan
    if cell.cone_accel_max_mps2 is not None:
        _, acc = tcp_velocity_acceleration(arm, q, qd, qdd)
        cone = float(np.sqrt(np.max(np.einsum("ij,ij->i", acc, acc))))
        checks["cone_accel_ok"] = cone <= cell.cone_accel_max_mps2 * (1 + LIMIT_RTOL)
        if not checks["cone_accel_ok"]:
            failures.append(
                f"cone acceleration {cone:.6g} m/s² > limit {cell.cone_accel_max_mps2:g} m/s²"
            )
    checks["cycle_time_ok"] = T <= cell.max_cycle_s
    if not checks["cycle_time_ok"]:
        failures.append(f"cycle time {T:.3f} s > max_cycle_s {cell.max_cycle_s:g} s")
    return VerificationReport(
        ok=not failures,
        failures=tuple(failures),
        samples=len(t_all),
        limits_ok=limits_ok,
        level_error_max_rad=level_max,
        min_singularity_margin_m=margin,
        max_cone_accel_mps2=cone,
        max_velocity_ratio=v_ratio,
        max_acceleration_ratio=a_ratio,
        max_jerk_ratio=j_ratio,
        checks=checks,
    )
