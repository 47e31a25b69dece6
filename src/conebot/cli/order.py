"""``conebot order`` (the main job): plan, verify and print one cycle, text or JSON, and write
its files (CSV, pictures). Orders back to back are ``conebot serve`` (:mod:`conebot.cli.serve`).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from typing import Any

import numpy as np

from conebot.cli.args import (
    EXIT_OK,
    UsageError,
    add_cell,
    add_json,
    add_law,
    add_people,
    add_pictures,
    bounded,
    cell_from,
    flag,
    people_from,
)
from conebot.cli.output import dumps, emit, say, write_csv
from conebot.cli.pictures import check_picture_flags, order_pictures
from conebot.cli.safety import ssm_report
from conebot.errors import InfeasibleError
from conebot.planning import Cell, Plan, VerificationReport, parse_order, plan_order

DEFAULT_DT_S = 0.01
MAX_CSV_ROWS = 1_000_000
"""Largest CSV the command line writes (~130 MB); a smaller --dt is refused."""


def plan_json(plan: Plan, report: VerificationReport, cell: Cell) -> dict[str, Any]:
    """The plan and its verification as the JSON of ``conebot order --json``."""
    return {
        "order": list(plan.order),
        "feasible": report.ok,
        "cycle_time_s": plan.cycle_time_s,
        "law": plan.law,
        "cone_slowdown_s": plan.cone_slowdown_s,
        "sensing": sensing_json(plan, report, cell),
        "segments": [
            {
                "from": sg.origin,
                "to": sg.target,
                "start_s": sg.start_s,
                "duration_s": sg.duration_s,
                "q_from": sg.q_from,
                "q_to": sg.q_to,
            }
            for sg in plan.moves
        ],
        "legs": _legs(plan),
        "route": list(report.route),
        "dwells_s": list(report.dwells_s),
        "min_clearance_m": report.min_clearance_m,
        "clearance_pair": list(report.clearance_pair),
        "clearance_t_s": report.clearance_t_s,
        "dwells": [
            {"station": sg.origin, "start_s": sg.start_s, "duration_s": sg.duration_s}
            for sg in plan.segments
            if sg.kind == "dwell"
        ],
        "branches": dict(zip([a for a, _ in plan.arrivals], plan.branches, strict=True)),
        "checks": {
            "limits_ok": report.limits_ok,
            "level_error_max_rad": report.level_error_max_rad,
            "min_singularity_margin": report.min_singularity_margin_m,
            "max_cone_accel_mps2": report.max_cone_accel_mps2,  # null where not bounded
            "max_velocity_ratio": report.max_velocity_ratio,
            "max_acceleration_ratio": report.max_acceleration_ratio,
            "max_jerk_ratio": report.max_jerk_ratio,  # null: infinite (acceleration steps)
            "samples": report.samples,
            **report.checks,
        },
    }


def sensing_json(plan: Plan, report: VerificationReport, cell: Cell) -> dict[str, Any]:
    """What the people sensor must see for the plan and what its range costs (issue 27):
    ``range_m`` null where the cell states none."""
    R = cell.ssm.sensing_range_m
    return {
        "range_m": R if math.isfinite(R) else None,
        "need_m": report.sensing_need_m,
        "need_at": report.sensing_need_at,
        "max_protective_m": report.max_protective_m,
        "slowdown_s": plan.sensing_slowdown_s,
    }


def sensing_text(plan: Plan, report: VerificationReport, cell: Cell) -> str:
    """The sensor's line of ``conebot order``: what this plan needs, what the range costs."""
    R = cell.ssm.sensing_range_m
    cost = (
        "no sensing range stated ([ssm] sensing_range_m)"
        if not math.isfinite(R)
        else f"the {R:g} m sensing range costs "
        + (f"{plan.sensing_slowdown_s:.3f} s" if plan.sensing_slowdown_s > 0 else "nothing")
    )
    return (
        f"  people sensor: this plan needs {report.sensing_need_m:.3f} m "
        f"({report.sensing_need_at}; S_p up to {report.max_protective_m:.3f} m); {cost}"
    )


def _legs(plan: Plan) -> list[dict[str, Any]]:
    """Each leg (station to station) and its path: straight, or a detour through N vias."""
    legs: list[dict[str, Any]] = []
    for sg in plan.moves:
        if sg.origin != "via":
            legs.append({"from": sg.origin, "to": sg.target, "start_s": sg.start_s, "vias": 0})
        else:
            legs[-1]["vias"] += 1
        if sg.target != "via":
            legs[-1]["to"] = sg.target
            legs[-1]["end_s"] = sg.start_s + sg.duration_s
    for leg in legs:
        leg["path"] = "straight" if leg["vias"] == 0 else f"detour with {leg['vias']} via(s)"
    return legs


def plan_text(plan: Plan, report: VerificationReport, cell: Cell) -> str:
    """The plan's timeline and its verification as the text of ``conebot order``."""
    lines = [
        f"order: {' → '.join(plan.order)} (flavor 1 at the bottom)   cell: {cell.name}   "
        f"law: {plan.law}",
        f"{'#':>2s}  {'from → to':26s} {'start [s]':>9s} {'move [s]':>9s} {'dwell [s]':>9s} "
        f"{'done at [s]':>11s}  dwell",
    ]
    segs = list(plan.segments)
    k = 0
    for i, sg in enumerate(segs):
        if sg.kind != "move":
            continue
        k += 1
        nxt = segs[i + 1] if i + 1 < len(segs) and segs[i + 1].kind == "dwell" else None
        dwell = nxt.duration_s if nxt else 0.0
        done = sg.start_s + sg.duration_s + dwell
        lines.append(
            f"{k:2d}  {sg.origin + ' → ' + sg.target:26s} {sg.start_s:9.3f} {sg.duration_s:9.3f} "
            f"{dwell:9.3f} {done:11.3f}  {nxt.label if nxt else ''}"
        )
    bounded = cell.cone_accel_max_mps2 is not None
    lines.append(
        f"cycle time: {plan.cycle_time_s:.3f} s (limit {cell.max_cycle_s:g} s)"
        + (f"; the cone acceleration bound costs {plan.cone_slowdown_s:.3f} s" if bounded else "")
    )
    if any(b != "joints" for b in plan.branches):
        lines.append(
            "IK branches: "
            + ", ".join(f"{a}={b}" for (a, _), b in zip(plan.arrivals, plan.branches, strict=True))
        )
    cone = (
        f"{report.max_cone_accel_mps2:.4f} m/s² (limit {cell.cone_accel_max_mps2:g})"
        if bounded
        else "not bounded"
    )
    lines += [
        f"verifier ({report.samples} exact instants: law breakpoints, velocity turns and "
        f"zeros{'; the cone acceleration also every ≤ 1 ms' if bounded else ''}; the margin "
        f"proven on every move): " + ("PASS" if report.ok else "FAIL"),
        f"  joint limits {'ok' if report.limits_ok else 'VIOLATED'}: peak |q̇|/v "
        f"{report.max_velocity_ratio:.3f}, |q̈|/a {report.max_acceleration_ratio:.3f}, "
        f"|q⃛|/j {report.max_jerk_ratio:.3f}",
        f"  level error max {report.level_error_max_rad:.2e} rad;  singularity margin min "
        f"{report.min_singularity_margin_m:.4f} m (required {cell.singularity_margin_m:g});  "
        f"cone acceleration max {cone}",
        f"  clearance min {report.min_clearance_m:.4f} m ({report.clearance_pair[0]} ↔ "
        f"{report.clearance_pair[1]} at {report.clearance_t_s:.3f} s; required "
        f"{cell.clearance_m:g} m to fixtures);  route {' → '.join(report.route)}",
        sensing_text(plan, report, cell),
    ]
    lines += [f"  FAILED: {f}" for f in report.failures]
    return "\n".join(lines)


def _write_csv(path: str, plan: Plan, dt: float) -> None:
    rows = plan.cycle_time_s / dt
    if rows > MAX_CSV_ROWS:
        raise UsageError(
            f"--dt {dt:g}: {rows:.3g} samples for a {plan.cycle_time_s:.3f} s cycle; allowed: "
            f"--dt ≥ {plan.cycle_time_s / MAX_CSV_ROWS:.3g} s (at most {MAX_CSV_ROWS} rows)"
        )
    t, q, qd, qdd = plan.sample(dt)
    header = ["t"] + [f"{n}{j}" for n in ("q", "qd", "qdd") for j in range(1, 5)]
    with flag("--csv"):
        write_csv(path, header, np.column_stack([t, q, qd, qdd]))


def cmd_order(args: argparse.Namespace) -> int:
    """``conebot order FLAVOR..``: plan, verify and print one cycle (and its files)."""
    if args.dt is not None and not args.csv:
        raise UsageError("--dt only applies with --csv FILE")
    dt = args.dt if args.dt is not None else DEFAULT_DT_S
    if not (math.isfinite(dt) and dt > 0):
        raise UsageError(f"--dt must be finite and > 0, got {dt:g}")
    if args.csv is not None and not args.csv.strip():
        raise UsageError("--csv: an empty file name was given")
    check_picture_flags(args)
    cell = cell_from(args)
    if args.sensing_range is not None:  # the cell's [ssm] sensing_range_m, for this order
        cell = replace(cell, ssm=replace(cell.ssm, sensing_range_m=args.sensing_range))
    people = people_from(args)
    if people and not (args.ssm or args.animate or args.html):
        raise UsageError(
            "--sphere/--track need --ssm, --animate or --html (or use 'conebot collide')"
        )
    order = parse_order(cell, args.flavors, where="FLAVOR arguments")
    try:
        return _serve_one(args, cell, order, people, dt)
    except InfeasibleError as exc:
        if args.json:
            say(dumps({"order": list(order), "feasible": False, "reason": str(exc)}))
        raise


def _serve_one(
    args: argparse.Namespace, cell: Cell, order: tuple[str, ...], people: list[Any], dt: float
) -> int:
    plan = plan_order(order, cell, law=args.law)  # verified, once
    report = plan.verification
    if report is None:  # plan_order always verifies; a plan without a report is a bug
        raise InfeasibleError(f"order {' '.join(order)}: the plan carries no verification")
    if args.csv:
        _write_csv(args.csv, plan, dt)
    payload, text = plan_json(plan, report, cell), plan_text(plan, report, cell)
    if report.peak_torque_ratio:  # issue 13: the motors' share of their limits (verified)
        ratio = list(report.peak_torque_ratio)
        payload["peak_torque_ratio"] = ratio
        text += "\n  peak torque / limit: " + ", ".join(
            f"j{j + 1} {r:.3f}" for j, r in enumerate(ratio)
        )
    safe = None
    if args.ssm:
        safe, ssm_payload, ssm_text = ssm_report(plan, cell, people)
        payload.update(ssm_payload)
        text += ssm_text
    pictures = order_pictures(args, plan, cell, people, safe)
    if pictures:
        payload["pictures"] = pictures
        text += "".join(f"\nwrote {p}" for p in pictures)
    emit(args, payload, text)
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``order`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "order",
        help="serve one order: plan, verify and print the timeline (the main job)",
        description=(
            "Plan one order cycle: home → cone → each flavor (flavor 1 at the bottom) → "
            "customer → home, minimum-time, the cone level all the way, and check it with the "
            "independent verifier. Exit 1 when the order cannot be served (over the cell's "
            "cycle limit, or infeasible), 2 for a bad flavor, cell or flag."
        ),
        epilog=(
            "examples:\n  conebot order vanilla chocolate mango\n"
            "  conebot order mango --cell compact --json\n"
            "  conebot order vanilla vanilla --law trapezoid --csv cycle.csv --dt 0.005\n"
            "  conebot order vanilla --cell compact --ssm \\\n"
            "      --sphere 0.45,-3,0.35:0.45,3,0.35:0.15:0:4\n"
            "  conebot order vanilla chocolate mango --animate cycle.gif --speed 4\n"
            "  conebot order vanilla chocolate mango --sensing-range 4   # a 4 m tracker"
        ),
    )
    p.add_argument("flavors", nargs="*", metavar="FLAVOR", help="1 to 3 flavors, bottom first")
    add_cell(p)
    add_law(p)
    add_json(p)
    p.add_argument("--csv", metavar="FILE", help="write the sampled trajectory as CSV")
    p.add_argument(
        "--dt", type=float, default=None, help=f"CSV sample step in s (default {DEFAULT_DT_S})"
    )
    p.add_argument(
        "--ssm",
        action="store_true",
        help="re-time the plan with speed-and-separation monitoring (ISO/TS 15066)",
    )
    p.add_argument(
        "--sensing-range",
        type=bounded(float, 0.01, 1000.0, " m"),
        default=None,
        metavar="M",
        help="how far from the arm the people tracker sees [m] (default: the cell's [ssm] "
        "sensing_range_m); moves are slowed until it suffices",
    )
    add_people(p, alias=True)
    add_pictures(p)
    p.set_defaults(func=cmd_order)
