"""conebot's command line: parse → convert units → call the library → print text or JSON.

Exit codes: 0 success; 1 a well-formed request that cannot be met (unreachable target,
infeasible order, an arm fault during a run); 2 a usage error (bad flag, bad number, invalid
arm or cell file, an output path that cannot take the output, an arm that cannot be reached, a
database or port another process holds); 130 interrupted by Ctrl-C (a sweep first writes what
finished).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from conebot._lock import LockedError
from conebot._version import __version__
from conebot.cli import (
    export,
    ik,
    kinematics,
    order,
    pictures,
    replay,
    robot,
    safety,
    serve,
    shop,
    simulate,
    sweep,
)
from conebot.cli.args import EXIT_INTERRUPTED, EXIT_UNMET, EXIT_USAGE, Parser, UsageError
from conebot.cli.output import say
from conebot.errors import ConebotError, ConfigError, InputError, OrderError
from conebot.robot.driver import DriverError


def build_parser() -> Parser:
    """The ``conebot`` parser with every command."""
    parser = Parser(
        prog="conebot",
        description=(
            "conebot: kinematics and order planning for a 4-DOF soft-serve ice-cream robot.\n"
            "Joint angles are radians unless --deg; lengths are metres."
        ),
        epilog=(
            "examples:\n"
            "  conebot order vanilla chocolate mango    serve an order on the paper's cell\n"
            "  python -m conebot order vanilla    the same command line, as a module\n"
            "  conebot fk 0 0 0 0                 tool pose at home (1.414, 0, 0.586) m\n"
            "  conebot jacobian 10 20 30 15 --deg\n"
            "  conebot singularity 0 0 135 0 --deg   elbow stretched (γ = 45°)\n"
            "  conebot singularity 45 45 32 81 --deg --paper-table   the paper's planar table\n"
            "  conebot symbolic --jacobian --latex\n"
            "  conebot ik 0.5 0.2 1.3                 all four level-cone IK branches\n"
            "  conebot ik-compare --n 1000\n"
            "  conebot collide mango --sphere -1,1,2.5:0.5,1,2.5:0.25:0:20\n"
            "  conebot show 30 20 40 0 --deg --frames -o arm.png\n"
            "  conebot export urdf --cell compact -o compact.urdf\n"
            "  conebot export moveit ws/src/compact_moveit_config --cell compact   for MoveIt 2\n"
            "  conebot simulate vanilla chocolate mango --cell compact\n"
            "  conebot run vanilla mango --cell compact --driver mujoco   an order, closed loop\n"
            "  conebot run vanilla --cell compact --record run.mcap && conebot replay run.mcap\n"
            "  conebot arm status --driver dynamixel --port /dev/ttyUSB0 --cell compact\n"
            "  conebot shop --cell compact          the order service: kiosk, operator, robot\n"
            "  conebot sweep safety --cell compact --people 4 --scenarios 2000"
        ),
    )
    parser.add_argument("--version", action="version", version=f"conebot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for family in (
        order,
        serve,
        kinematics,
        ik,
        safety,
        pictures,
        export,
        simulate,
        robot,
        replay,
        shop,
        sweep,
    ):
        family.register(sub)
    return parser


def _one_line(exc: Exception) -> str:
    """The message on one line: a newline the user typed into a value is shown as \\n."""
    return str(exc).replace("\r", "\\r").replace("\n", "\\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``conebot`` console script; returns the exit code."""
    for stream in (sys.stdout, sys.stderr):  # a terminal that cannot show '→' gets '?'
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="replace")
    args = build_parser().parse_args(argv)
    prog = f"conebot {args.command}"
    try:
        code = int(args.func(args))
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except (UsageError, ConfigError, InputError, OrderError, DriverError, LockedError) as exc:
        say(f"{prog}: error: {_one_line(exc)}", sys.stderr)
        return EXIT_USAGE
    except ConebotError as exc:
        say(f"{prog}: {_one_line(exc)}", sys.stderr)
        return EXIT_UNMET
    except KeyboardInterrupt:  # Ctrl-C: one line, no traceback (a sweep wrote its results)
        say(f"{prog}: interrupted", sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # `conebot … | head`: the reader left; say nothing more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_UNMET
