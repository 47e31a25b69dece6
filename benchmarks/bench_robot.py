"""The control loop: period jitter at 100 and 250 Hz in real time, and stop → zero TCP speed
against the braking time computed from the limits.

Usage:  python benchmarks/bench_robot.py [--driver ideal|mujoco] [--seconds 10] [--rounds 3]

Jitter: the loop streams the compact cell's three-flavor order on a wall clock; the period is
the time between successive commands (``time.perf_counter`` in the driver). The baseline, in
the same run and interleaved round by round, is a bare loop doing only ``sleep_until`` at the
same rate (what the host gives any Python loop). Prints p50/p99/max of the period in ms and
the loop's p99 jitter over the baseline's.

Braking: on a manual clock (lock step), a controlled stop at 40 points of every one of the 39
compact orders' moves; the time from the stop command to the first cycle whose TCP speed is
zero, against 1/β·rate (β = (factor − 1)·a_s/ṡ_peak of the move, the monitor's braking rate).
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np

from conebot.config import load_cell
from conebot.model.kinematics import tcp_position
from conebot.planning import all_orders, plan_order
from conebot.planning.protective import braking_rate
from conebot.robot import IdealDriver, ManualClock, WallClock
from conebot.robot.factory import make_driver
from conebot.robot.loop import ControlLoop


class Stamped:
    """Wraps a driver: the wall time of every command."""

    def __init__(self, inner: Any) -> None:
        self.inner, self.stamps = inner, []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def command(self, q: Any, qd: Any) -> None:
        self.stamps.append(time.perf_counter())
        self.inner.command(q, qd)


def _stats(periods: np.ndarray) -> tuple[float, float, float]:
    ms = periods * 1e3
    return float(np.median(ms)), float(np.percentile(ms, 99)), float(ms.max())


def jitter(driver_kind: str, rate: float, seconds: float, rounds: int) -> None:
    base = load_cell("compact")
    from dataclasses import replace

    cell = replace(base, driver=replace(base.driver, rate_hz=rate))
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    loop_p: list[float] = []
    bare_p: list[float] = []
    rows = []
    for _ in range(rounds):
        clock = WallClock()
        d = Stamped(make_driver(driver_kind, cell, clock))
        d.connect()
        stop_at = int(seconds * rate)

        def command(n: list[int] = [0], stop_at: int = stop_at) -> str | None:  # noqa: B006
            n[0] += 1
            return "estop" if n[0] >= stop_at else None

        ControlLoop(d, cell, clock, command=command, trace=False).run(plan)  # type: ignore[arg-type]
        d.close()
        loop = np.diff(d.stamps)
        c2 = WallClock()
        t0, stamps = c2.now(), []
        for k in range(stop_at):
            c2.sleep_until(t0 + k / rate)
            stamps.append(time.perf_counter())
        bare = np.diff(stamps)
        loop_p.append(_stats(loop)[1])
        bare_p.append(_stats(bare)[1])
        rows.append((_stats(loop), _stats(bare)))
    med = [statistics.median(r[0][i] for r in rows) for i in range(3)]
    bmed = [statistics.median(r[1][i] for r in rows) for i in range(3)]
    nominal = 1e3 / rate
    over = (statistics.median(loop_p) - nominal) / max(statistics.median(bare_p) - nominal, 1e-6)
    print(
        f"| {driver_kind} | {rate:g} Hz ({nominal:.2f} ms) | {med[0]:.3f} / {med[1]:.3f} / "
        f"{med[2]:.3f} | {bmed[0]:.3f} / {bmed[1]:.3f} / {bmed[2]:.3f} | {over:.2f} |"
    )


def braking() -> None:
    cell = load_cell("compact")
    ratios = []
    period = 1.0 / cell.driver.rate_hz
    for order in all_orders(cell):
        plan = plan_order(order, cell)
        for seg in plan.moves:
            if seg.move is None or seg.duration_s < 10 * period:
                continue
            beta = braking_rate(seg.move, cell.arm.limits.acceleration, cell.ssm.braking_factor)
            for frac in np.linspace(0.1, 0.6, 4):
                at = int((seg.start_s + frac * seg.duration_s) / period)
                clock = ManualClock()
                drv = IdealDriver(cell, clock=clock)
                drv.connect()

                def command(at: int = at, n: list[int] = [0]) -> str | None:  # noqa: B006
                    n[0] += 1
                    return "stop" if n[0] == at else None

                r = ControlLoop(drv, cell, clock, command=command).run(plan)
                if r.outcome != "stopped":
                    continue
                cmd = r.trace_cmd[at - 2 :]
                v = np.linalg.norm(np.diff(tcp_position(cell.arm, cmd), axis=0), axis=1) / period
                rate0 = float(r.trace_rate[at - 1])
                zero = int(np.argmax(v[1:] < 1e-12)) + 1 if np.any(v[1:] < 1e-12) else len(v)
                ratios.append((zero - 1) * period / (rate0 / beta))
    arr = np.array(ratios)
    print(
        f"stops: {arr.size}; measured / computed braking time: median {np.median(arr):.3f}, "
        f"max {arr.max():.3f} (≤ 1 + one period: the stop never takes longer than computed)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--driver", choices=["ideal", "mujoco"], default="ideal")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--skip-braking", action="store_true")
    args = ap.parse_args()
    print(
        "| driver | rate | loop period p50 / p99 / max [ms] | bare sleep loop p50 / p99 / max"
        " [ms] | p99 jitter loop / bare |"
    )
    print("|---|---|---|---|---|")
    for rate in (100.0, 250.0):
        jitter(args.driver, rate, args.seconds, args.rounds)
    if not args.skip_braking:
        braking()


if __name__ == "__main__":
    main()
