"""``conebot export urdf|mjcf|trajectory|bag``: the arm, the cell and plans for other tools."""

from __future__ import annotations

import argparse
import math
from typing import Any

from conebot.cli.args import EXIT_OK, UsageError, add_cell, add_json, add_law, cell_from, flag
from conebot.cli.output import emit
from conebot.planning import parse_order, plan_order

KINDS = ("urdf", "mjcf", "trajectory", "bag")
MIN_DT_S = 1e-3


def cmd_export(args: argparse.Namespace) -> int:
    """``conebot export``: write the URDF, MJCF, trajectory or bag file."""
    if not args.output.strip():
        raise UsageError("-o/--output: an empty file name was given")
    cell = cell_from(args)
    needs_order = args.kind in ("trajectory", "bag")
    if args.flavors and not needs_order:
        raise UsageError(f"export {args.kind} takes no FLAVOR (only trajectory and bag do)")
    if args.dt is not None and not needs_order:
        raise UsageError("--dt only applies to export trajectory and bag")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt >= MIN_DT_S):
        raise UsageError(f"--dt must be finite and ≥ {MIN_DT_S:g} s, got {args.dt:g}")
    payload: dict[str, Any] = {"kind": args.kind, "cell": cell.name, "file": args.output}
    if args.kind == "urdf":
        from conebot.export.urdf import write_urdf

        with flag("-o/--output"):
            write_urdf(args.output, cell.arm, link_radius=cell.geometry.link_radius)
    elif args.kind == "mjcf":
        from conebot.export.mjcf import write_mjcf

        with flag("-o/--output"):
            write_mjcf(args.output, cell)
    else:
        from conebot.export.trajectory import DEFAULT_DT_S, write_bag, write_trajectory

        order = parse_order(cell, args.flavors, where="FLAVOR arguments")
        plan = plan_order(order, cell, law=args.law)
        dt = DEFAULT_DT_S if args.dt is None else args.dt
        writer = write_bag if args.kind == "bag" else write_trajectory
        with flag("-o/--output"):
            writer(args.output, plan, dt)
        payload.update(order=list(order), cycle_time_s=plan.cycle_time_s)
    emit(args, payload, f"wrote {args.output} ({args.kind} of cell '{cell.name}')")
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``export`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "export",
        help="write the arm (URDF), the cell (MJCF) or a plan (ROS 2 trajectory, bag)",
        description=(
            "Export for other tools: 'urdf' the cell's arm with inertials, limits and capsule "
            "collision geometry; 'mjcf' the whole cell for MuJoCo (needs an [arm.dynamics] "
            "table); 'trajectory' an order's plan as a ROS 2 trajectory_msgs/JointTrajectory "
            "(.json for JSON, else YAML); 'bag' the same in a new rosbag2 folder, logged at "
            "the export's wall time, with the plan's /joint_states at every point (needs "
            "rosbags: pip install 'conebot[bag]')."
        ),
        epilog=(
            "examples:\n  conebot export urdf --cell compact -o compact.urdf\n"
            "  conebot export mjcf --cell compact -o compact.xml\n"
            "  conebot export trajectory vanilla mango --cell compact -o plan.yaml\n"
            "  conebot export bag vanilla --cell compact -o plan_bag"
        ),
    )
    p.add_argument("kind", choices=KINDS, help="what to write")
    p.add_argument("flavors", nargs="*", metavar="FLAVOR",
                   help="trajectory, bag: 1 to 3 flavors, bottom first")  # fmt: skip
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="file (bag: folder)")
    p.add_argument("--dt", type=float, default=None,
                   help="trajectory, bag: spacing of the points in s (default 0.01, ≥ 0.001)")
    add_cell(p)
    add_law(p)
    add_json(p)
    p.set_defaults(func=cmd_export)
