"""``conebot export urdf|srdf|moveit|mjcf|trajectory|bag``: the cell and plans for other tools."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path
from typing import Any

from conebot.cli.args import EXIT_OK, UsageError, add_cell, add_json, add_law, cell_from, flag
from conebot.cli.output import emit
from conebot.planning import parse_order, plan_order

KINDS = ("urdf", "srdf", "moveit", "mjcf", "trajectory", "bag")
MIN_DT_S = 1e-3
_MAINTAINER = re.compile(r"^\s*(?P<name>[^<>]*?)\s*<(?P<email>[^<>]+)>\s*$")


def _moveit_only(args: argparse.Namespace) -> None:
    """--force, --package and --maintainer belong to export moveit."""
    if args.kind == "moveit":
        return
    for name, given in (
        ("--force", args.force),
        ("--package", args.package is not None),
        ("--maintainer", args.maintainer is not None),
    ):
        if given:
            raise UsageError(f"{name} only applies to export moveit")


def _target(args: argparse.Namespace) -> str:
    """The file (or the moveit folder) to write: -o, or moveit's DIR argument."""
    if args.kind == "moveit":
        if len(args.flavors) > 1 or (args.flavors and args.output is not None):
            raise UsageError(
                "export moveit takes one DIR (or -o DIR), got "
                + " ".join([*args.flavors, *([args.output] if args.output else [])])
            )
        target = args.flavors[0] if args.flavors else args.output
        if target is None:
            raise UsageError("export moveit needs the package's DIR")
        return str(target)
    if args.output is None:
        raise UsageError(f"export {args.kind} needs -o/--output FILE")
    return str(args.output)


def _moveit(args: argparse.Namespace, cell: Any, target: str) -> dict[str, Any]:
    """Write the MoveIt package; the payload's extra fields."""
    from conebot.export.moveit import (
        DEFAULT_MAINTAINER,
        check_maintainer,
        check_package,
        package_name,
        write_moveit_package,
    )

    maintainer = DEFAULT_MAINTAINER
    if args.maintainer is not None:
        m = _MAINTAINER.match(args.maintainer)
        if m is None:
            raise UsageError(f"--maintainer: expected 'NAME <EMAIL>', got {args.maintainer!r}")
        with flag("--maintainer"):
            maintainer = check_maintainer(m["name"], m["email"])
    with flag("--package"):
        package = check_package(args.package or package_name(cell))
    folder = Path(target)
    try:
        is_dir = folder.is_dir()
    except OSError as exc:  # a name the system cannot look up (too long, …)
        raise UsageError(f"DIR {target}: cannot be written ({exc.strerror})") from None
    if is_dir and any(folder.iterdir()) and not args.force:
        raise UsageError(
            f"DIR {target}: exists and is not empty; give a new or empty folder, "
            "or --force to write into it"
        )
    with flag("DIR"):
        written = write_moveit_package(
            folder, cell, package=package, maintainer=maintainer, force=args.force
        )
    return {"package": package, "files": [str(p.relative_to(folder)) for p in written]}


def cmd_export(args: argparse.Namespace) -> int:
    """``conebot export``: write the URDF, SRDF, MoveIt package, MJCF, trajectory or bag."""
    _moveit_only(args)
    target = _target(args)
    if not target.strip():
        which = "-o/--output" if args.output is not None else "DIR"
        raise UsageError(f"{which}: an empty file name was given")
    needs_order = args.kind in ("trajectory", "bag")
    if args.flavors and not needs_order and args.kind != "moveit":
        raise UsageError(f"export {args.kind} takes no FLAVOR (only trajectory and bag do)")
    if args.dt is not None and not needs_order:
        raise UsageError("--dt only applies to export trajectory and bag")
    if args.dt is not None and not (math.isfinite(args.dt) and args.dt >= MIN_DT_S):
        raise UsageError(f"--dt must be finite and ≥ {MIN_DT_S:g} s, got {args.dt:g}")
    cell = cell_from(args)
    payload: dict[str, Any] = {"kind": args.kind, "cell": cell.name, "file": target}
    if args.kind == "urdf":
        from conebot.export.urdf import write_cell_urdf

        with flag("-o/--output"):
            write_cell_urdf(target, cell)
    elif args.kind == "srdf":
        from conebot.export.srdf import write_srdf

        with flag("-o/--output"):
            write_srdf(target, cell)
    elif args.kind == "moveit":
        payload.update(_moveit(args, cell, target))
        emit(
            args,
            payload,
            f"wrote {target} (ROS 2 package {payload['package']} of cell "
            f"'{cell.name}': {len(payload['files'])} files)",
        )
        return EXIT_OK
    elif args.kind == "mjcf":
        from conebot.export.mjcf import write_mjcf

        with flag("-o/--output"):
            write_mjcf(target, cell)
    else:
        from conebot.export.trajectory import DEFAULT_DT_S, write_bag, write_trajectory

        order = parse_order(cell, args.flavors, where="FLAVOR arguments")
        plan = plan_order(order, cell, law=args.law)
        dt = DEFAULT_DT_S if args.dt is None else args.dt
        writer = write_bag if args.kind == "bag" else write_trajectory
        with flag("-o/--output"):
            writer(target, plan, dt)
        payload.update(order=list(order), cycle_time_s=plan.cycle_time_s)
    emit(args, payload, f"wrote {target} ({args.kind} of cell '{cell.name}')")
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``export`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "export",
        help="write the robot description (URDF, SRDF, a MoveIt package), the cell (MJCF) "
        "or a plan (ROS 2 trajectory, bag)",
        description=(
            "Export for other tools: 'urdf' the cell's robot description (the arm with "
            "inertials, limits, collision and visual geometry, the fixtures fixed to 'world', "
            "a <ros2_control> block on ros2_control's mock hardware); 'srdf' MoveIt's semantic "
            "description (the group, the cone, the stations, the collision pairs that are "
            "adjacent or proven never to touch); 'moveit' a ROS 2 package DIR for MoveIt 2 "
            "(package.xml, CMakeLists.txt, config/, launch/; build it with colcon); 'mjcf' the "
            "whole cell for MuJoCo (urdf, srdf, moveit and mjcf need an [arm.dynamics] table); "
            "'trajectory' an order's plan as a ROS 2 trajectory_msgs/JointTrajectory (.json "
            "for JSON, else YAML); 'bag' the same in a new rosbag2 folder, logged at the export's "
            "wall time, with the plan's /joint_states at every point (needs rosbags: pip "
            "install 'conebot[bag]')."
        ),
        epilog=(
            "examples:\n  conebot export urdf --cell compact -o compact.urdf\n"
            "  conebot export srdf --cell compact -o compact.srdf\n"
            "  conebot export moveit ws/src/conebot_compact_moveit_config --cell compact\n"
            "  conebot export moveit pkg --cell counter --package counter_moveit_config --force\n"
            "  conebot export mjcf --cell compact -o compact.xml\n"
            "  conebot export trajectory vanilla mango --cell compact -o plan.yaml\n"
            "  conebot export bag vanilla --cell compact -o plan_bag"
        ),
    )
    p.add_argument("kind", choices=KINDS, help="what to write")
    p.add_argument(
        "flavors",
        nargs="*",
        metavar="FLAVOR",
        help="trajectory, bag: 1 to 3 flavors, bottom first; moveit: the package DIR",
    )
    p.add_argument(
        "-o",
        "--output",
        default=None,
        metavar="FILE",
        help="file (bag: folder; moveit: the package DIR)",
    )
    p.add_argument(
        "--dt",
        type=float,
        default=None,
        help="trajectory, bag: spacing of the points in s (default 0.01, ≥ 0.001)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="moveit: write into a DIR that is not empty (other files stay)",
    )
    p.add_argument(
        "--package",
        default=None,
        metavar="NAME",
        help="moveit: the package name (default conebot_CELL_moveit_config)",
    )
    p.add_argument(
        "--maintainer",
        default=None,
        metavar="'NAME <EMAIL>'",
        help="moveit: package.xml's maintainer (default 'conebot user <user@example.com>')",
    )
    add_cell(p)
    add_law(p)
    add_json(p)
    p.set_defaults(func=cmd_export)
