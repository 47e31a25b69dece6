"""``conebot run`` (one verified order on a driver, closed loop) and ``conebot arm`` (bring-up:
read the arm, move it home, hold it, release it)."""

from __future__ import annotations

import argparse
import math
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from typing import Any

import numpy as np

from conebot.cli.args import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_UNMET,
    UsageError,
    add_cell,
    add_json,
    add_law,
    add_people,
    bounded,
    cell_from,
    people_from,
)
from conebot.cli.output import emit, say
from conebot.cli.replay import add_record, open_recorder
from conebot.model.cell import Cell

DRIVER_HELP = (
    "the arm: ideal (position = command), mujoco (the physics twin in closed loop) "
    "or dynamixel (real servos on --port)"
)


def add_driver(p: argparse.ArgumentParser) -> None:
    """``--driver``, ``--port DEV``, ``--baud B``."""
    p.add_argument(
        "--driver",
        choices=["ideal", "mujoco", "dynamixel"],
        default="ideal",
        help=DRIVER_HELP + " (default ideal)",
    )
    p.add_argument("--port", metavar="DEV", help="the Dynamixel bus's serial port")
    p.add_argument(
        "--baud",
        type=bounded(int, 9600, 4_500_000),
        default=None,
        help="bus speed [bit/s] (default: the cell's [driver] baud)",
    )


def open_arm(args: argparse.Namespace, cell: Cell, stack: ExitStack) -> Any:
    """The driver named on the command line, connected (and its port locked); closed by
    ``stack``. Motors run on the wall clock; the simulated ones in lock step."""
    from conebot._lock import ProcessLock, port_lock_path
    from conebot.robot.clock import ManualClock, WallClock
    from conebot.robot.factory import make_driver

    if args.driver != "dynamixel" and args.port:
        raise UsageError(f"--port {args.port}: only the dynamixel driver has a port")
    if args.driver == "dynamixel" and not args.port:
        raise UsageError("--driver dynamixel needs --port DEV (e.g. /dev/ttyUSB0)")
    if args.driver == "mujoco" and cell.arm.dynamics is None:
        raise UsageError(
            f"--cell: cell '{cell.name}' has no [arm.dynamics] table; the MuJoCo "
            "twin needs masses and motor torques"
        )
    if args.port:
        lock = ProcessLock(port_lock_path(args.port), f"serial port {args.port}")
        stack.callback(lock.release)
    clock = WallClock() if args.driver == "dynamixel" else ManualClock()
    driver = make_driver(args.driver, cell, clock, port=args.port, baud=args.baud)
    driver.connect()
    stack.callback(driver.close)
    return driver, clock


@contextmanager
def _ctrl_c_stops() -> Iterator[Callable[[], str | None]]:
    """While an arm runs, Ctrl-C (SIGINT) asks for a controlled stop (the arm brakes along its
    path and holds) instead of ending the process mid-motion; a second Ctrl-C asks for an
    emergency stop (hold at once). Yields the loop's command poll."""
    pending: list[str] = []
    count = [0]

    def handler(_sig: int, _frame: Any) -> None:
        count[0] += 1
        pending.append("stop" if count[0] == 1 else "estop")

    def command() -> str | None:
        return pending.pop(0) if pending else None

    old = signal.signal(signal.SIGINT, handler)
    try:
        yield command
    finally:
        signal.signal(signal.SIGINT, old)


def _deg(x: Any) -> list[float]:
    return [round(math.degrees(float(v)), 4) for v in x]


def _state_json(js: Any) -> dict[str, Any]:
    return {
        "t_s": js.t_s,
        "q_rad": js.q.tolist(),
        "q_deg": _deg(js.q),
        "qd_rad_s": js.qd.tolist(),
        "effort_nm": js.effort.tolist(),
        "torque_on": js.torque_on,
        "faults": [str(f) for f in js.faults],
    }


def cmd_run(args: argparse.Namespace) -> int:
    """``conebot run``: plan, verify and run one order on a driver; report how it went."""
    from tqdm import tqdm

    from conebot.planning import parse_order, plan_order
    from conebot.robot.loop import ControlLoop, People

    cell = cell_from(args)
    order = parse_order(cell, args.flavors, where="FLAVOR arguments")
    people = people_from(args)
    plan = plan_order(order, cell, law=args.law)

    def seen(t: float) -> People:
        on = [p for p in people if p.active(t)]
        return People(
            np.array([p.position(t) for p in on]).reshape(-1, 3),
            np.array([p.radius for p in on]),
            np.array([p.max_speed for p in on]),
            tuple(p.name for p in on),
        )

    with ExitStack() as stack:
        driver, clock = open_arm(args, cell, stack)
        start = driver.read()
        off = float(np.max(np.abs(start.q - plan.arrivals[0][1])))
        if off > cell.driver.station_tolerance:
            raise UsageError(
                f"the arm is {math.degrees(off):.3f}° from home; move it home "
                f"first: conebot arm home --driver {args.driver}"
            )
        rec = open_recorder(
            args, cell, source="run", order=list(order), driver=args.driver, law=plan.law
        )
        hooks = None
        if rec is not None:
            from conebot.robot.loop_recording import LoopRecording

            stack.enter_context(rec)  # closed (and kept) however the run ends
            hooks = LoopRecording(rec, 1.0 / driver.rate_hz, plan)
        bar = stack.enter_context(
            tqdm(
                total=round(plan.cycle_time_s, 2), unit="s", disable=args.json or None, leave=False
            )
        )
        last = [0.0]

        def tick(t: Any) -> None:
            bar.update(round(t.sigma - last[0], 2))
            last[0] = t.sigma
            if hooks is not None:
                hooks.on_tick(t)

        say(
            f"run: streaming {plan.cycle_time_s:.3f} s at {driver.rate_hz:g} Hz on the "
            f"{args.driver} driver (Ctrl-C: a controlled stop)",
            sys.stderr,
        )
        with _ctrl_c_stops() as asked:
            result = ControlLoop(
                driver,
                cell,
                clock,
                people=seen,
                on_tick=tick,
                command=asked,
                on_event=None if hooks is None else hooks.on_event,
                on_read=None if hooks is None else hooks.on_read,
            ).run(plan)
    err = result.tracking_error_max
    payload = {
        "order": list(order),
        "cell": cell.name,
        "driver": args.driver,
        "outcome": result.outcome,
        "reason": result.reason,
        "planned_cycle_s": plan.cycle_time_s,
        "measured_cycle_s": result.t_s,
        "cycles": result.cycles,
        "rate_hz": driver.rate_hz,
        "tracking_error_max_rad": err.tolist(),
        "tracking_error_max_deg": _deg(err),
        "ssm_events": [
            {"kind": e.kind, "t_s": e.t_s, "who": e.obstacle} for e in result.ssm_events
        ],
        "faults": [str(f) for f in result.faults],
        "final_q_rad": result.state.q.tolist(),
        "recording": args.record,
    }
    text = "\n".join(
        [
            f"run: {' → '.join(order)} on cell {cell.name}, driver {args.driver} at "
            f"{driver.rate_hz:g} Hz: {result.outcome}"
            + (f" ({result.reason})" if result.reason else ""),
            f"  cycle: planned {plan.cycle_time_s:.3f} s, run {result.t_s:.3f} s "
            f"({result.cycles} control cycles)",
            f"  tracking error max [deg]: {', '.join(f'{x:.4f}' for x in _deg(err))}",
            f"  SSM events: {len(result.ssm_events)}; faults: "
            + ("; ".join(str(f) for f in result.faults) or "none"),
            *([f"  recorded {args.record}"] if args.record else []),
        ]
    )
    emit(args, payload, text)
    if result.outcome == "stopped":
        return EXIT_INTERRUPTED
    return EXIT_OK if result.outcome == "done" else EXIT_UNMET


def cmd_arm(args: argparse.Namespace) -> int:
    """``conebot arm status|home|hold|release``."""
    from conebot.planning.recovery import plan_recovery
    from conebot.robot.loop import ControlLoop

    cell = cell_from(args)
    with ExitStack() as stack:
        driver, clock = open_arm(args, cell, stack)
        js = driver.read()
        payload: dict[str, Any] = {
            "action": args.action,
            "driver": args.driver,
            "cell": cell.name,
            "before": _state_json(js),
        }
        lines = [
            f"arm ({args.driver}): q = {_deg(js.q)} deg, torque "
            f"{'on' if js.torque_on else 'off'}, faults: "
            + ("; ".join(str(f) for f in js.faults) or "none")
        ]
        code = EXIT_OK
        if args.action == "home":
            plan = plan_recovery(cell, js.q, payload_kg=args.payload_kg)
            result = ControlLoop(driver, cell, clock).run(plan)
            js = result.state
            payload.update(
                outcome=result.outcome, reason=result.reason, duration_s=plan.cycle_time_s
            )
            lines.append(
                f"verified move home ({plan.cycle_time_s:.3f} s): {result.outcome}"
                + (f" ({result.reason})" if result.reason else "")
            )
            code = EXIT_OK if result.outcome == "done" else EXIT_UNMET
        elif args.action == "hold":
            driver.hold()
            lines.append("holding (torque on at the present position)")
        elif args.action == "release":
            driver.release()
            lines.append("released (torque off: the arm may fall under gravity)")
        if args.action != "status":
            js = driver.read()
            payload["after"] = _state_json(js)
    emit(args, payload, "\n".join(lines))
    return code


def register(sub: Any) -> None:
    """Add ``run`` and ``arm`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "run",
        help="run one verified order on a driver, closed loop (ideal, MuJoCo twin, Dynamixel)",
        description=(
            "Plan and verify an order, then stream it to the arm at the driver's control rate, "
            "reading the arm back every cycle: tracking checked against the cell's tolerance, "
            "faults stop the arm, people (--sphere, --track) watched by speed-and-separation "
            "monitoring on the measured configuration. Reports planned against measured cycle "
            "time, the largest tracking error per joint, SSM events and faults. The arm must "
            "start at home (see conebot arm home). Exit 1 when the run did not complete."
        ),
        epilog=(
            "examples:\n  conebot run vanilla chocolate mango --cell compact\n"
            "  conebot run mango --cell compact --driver mujoco --json\n"
            "  conebot run vanilla --cell compact --driver dynamixel --port /dev/ttyUSB0\n"
            "  conebot run mango --cell compact --sphere 0.6,-0.6,0.3:0.6,0.6,0.3:0.2:0:10\n"
            "  conebot run mango --cell compact --driver mujoco --record mango.mcap"
        ),
    )
    p.add_argument("flavors", nargs="+", metavar="FLAVOR", help="1 to 3 flavors, bottom first")
    add_cell(p)
    add_law(p)
    add_driver(p)
    add_people(p)
    add_record(p)
    add_json(p)
    p.set_defaults(func=cmd_run)
    a = sub.add_parser(
        "arm",
        help="bring-up: read the arm, move it home (verified), hold it, release it",
        description=(
            "status: read and print the arm's state. home: plan a verified recovery move from "
            "where the arm is to home (half the joints' limits, the cone kept no less level, "
            "every fixture's clearance) and run it. hold: torque on at the present position. "
            "release: torque off (the arm may fall under gravity)."
        ),
        epilog=(
            "examples:\n"
            "  conebot arm status --cell compact --driver dynamixel --port /dev/ttyUSB0\n"
            "  conebot arm home --cell compact --driver mujoco\n"
            "  conebot arm release --cell compact --driver dynamixel --port /dev/ttyUSB0"
        ),
    )
    a.add_argument("action", choices=["status", "home", "hold", "release"])
    add_cell(a)
    add_driver(a)
    a.add_argument(
        "--payload-kg",
        type=bounded(float, 0.0, 100.0, " kg"),
        default=0.0,
        help="what the arm holds, for the move home's torque check (0)",
    )
    add_json(a)
    a.set_defaults(func=cmd_arm)
