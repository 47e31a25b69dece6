"""``conebot collide``, and the speed-and-separation report of ``conebot order --ssm``."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from conebot.cli.args import EXIT_OK, add_cell, add_json, add_people, cell_from, people_from
from conebot.cli.output import emit
from conebot.model.shapes import MovingSphere
from conebot.planning import Cell, Contact, Plan, check_collisions, parse_order, plan_order
from conebot.safety import SafePlan, monitor_plan


def _contact_json(c: Contact | None) -> dict[str, Any] | None:
    if c is None:
        return None
    return {
        "t_s": c.start_s,
        "link": c.link,
        "obstacle": c.obstacle,
        "distance_m": c.min_distance_m,
    }


def cmd_collide(args: argparse.Namespace) -> int:
    """``conebot collide FLAVOR..``: the continuous-time contact report of one cycle."""
    cell = cell_from(args)
    people = people_from(args)
    order = parse_order(cell, args.flavors, where="FLAVOR arguments")
    plan = plan_order(order, cell)
    rep = check_collisions(plan, cell, people)
    payload = {
        "collision_free": rep.collision_free,
        "first_contact": _contact_json(rep.first_contact),
        "min_distance_m": rep.min_distance_m,
        "min_distance_t_s": rep.min_distance_t_s,
        "min_distance_pair": list(rep.min_distance_pair),
        "intervals": [
            {
                "start_s": c.start_s,
                "end_s": c.end_s,
                "link": c.link,
                "obstacle": c.obstacle,
                "min_distance_m": c.min_distance_m,
            }
            for c in rep.intervals
        ],
        "cycle_time_s": plan.cycle_time_s,
    }
    lines = [
        f"order: {' → '.join(plan.order)}   cell: {cell.name}   cycle {plan.cycle_time_s:.3f} s   "
        f"people: {', '.join(o.name for o in people) or 'none (static only)'}",
        ("collision-free" if rep.collision_free else f"{len(rep.intervals)} contact interval(s)")
        + f"; minimum clearance {rep.min_distance_m:.4f} m at t = {rep.min_distance_t_s:.3f} s "
        f"({rep.min_distance_pair[0]} ↔ {rep.min_distance_pair[1]})",
    ]
    for c in rep.intervals:
        lines.append(
            f"  {c.start_s:9.4f} – {c.end_s:9.4f} s  {c.link:6s} ↔ {c.obstacle:12s} "
            f"deepest {c.min_distance_m:.4f} m"
        )
    lines.append(
        f"continuous check: proven bound on relative motion, {rep.evaluations} pair "
        "distances evaluated"
    )
    emit(args, payload, "\n".join(lines))
    return EXIT_OK


def ssm_report(
    plan: Plan, cell: Cell, people: list[MovingSphere]
) -> tuple[SafePlan, dict[str, Any], str]:
    """Monitor the plan around people; the monitored plan, its JSON fields and its text."""
    safe = monitor_plan(plan, cell, people)
    moving = safe.rate > 0
    gap = safe.separation_m - safe.protective_m
    payload = {
        "events": [
            {
                "kind": e.kind,
                "t_s": e.t_s,
                "plan_time_s": e.plan_time_s,
                "separation_m": e.separation_m,
                "protective_distance_m": e.protective_distance_m,
                "obstacle": e.obstacle,
            }
            for e in safe.events
        ],
        "delay_s": safe.delay_s,
        "safe_cycle_time_s": safe.cycle_time_s,
        "min_margin_to_protective_m": float(np.min(gap[moving])) if moving.any() else None,
    }
    text = (
        f"\nspeed-and-separation monitoring ({len(people)} person(s), tick "
        f"{1000 * cell.ssm.tick_s:g} ms): cycle {safe.cycle_time_s:.3f} s, delay "
        f"{safe.delay_s:.3f} s"
    )
    for e in safe.events:
        text += (
            f"\n  {e.t_s:8.3f} s  {e.kind:10s} separation {e.separation_m:.3f} m, "
            f"S_p {e.protective_distance_m:.3f} m ({e.obstacle})"
        )
    return safe, payload, text


def register(sub: Any) -> None:
    """Add ``collide`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "collide",
        help="continuous-time contact report of an order against people and the cell",
        description=(
            "Plan the order, then check every instant (not just samples) for contact between "
            "the links, the cone and: people as moving spheres (--sphere, --track), the "
            "cell's boxes and floor, and the arm itself. Exit 0 with the report either way."
        ),
        epilog=(
            "examples:\n  conebot collide mango --sphere -1,1,2.5:0.5,1,2.5:0.25:0:20\n"
            "  conebot collide vanilla chocolate --track person.csv --radius 0.2 --json\n"
            "a sphere spec is X0,Y0,Z0:X1,Y1,Z1:R:T0:T1 (m, m, m, s, s): from (X0,Y0,Z0) at T0 "
            "to (X1,Y1,Z1) at T1"
        ),
    )
    p.add_argument("flavors", nargs="*", metavar="FLAVOR", help="1 to 3 flavors, bottom first")
    add_cell(p)
    add_people(p)
    add_json(p)
    p.set_defaults(func=cmd_collide)
