"""The MuJoCo twin in the loop: control-period jitter in real time, and tracking over every
compact order.

Usage:  python benchmarks/mujoco_driver.py [--quick] [--only jitter|tracking] [--json FILE]

* **Jitter.** A plain loop on a :class:`~conebot.robot.WallClock` at speed 1: sleep until the
  cycle's time (an absolute schedule, t₀ + k·T), read, command the compact three-flavor plan at
  that time; the period is the wall time between successive commands (p50, p99, max), at
  100 Hz (the cell's rate) and at 250 Hz, and overruns are periods over 1.5 T. The twin's own
  work per cycle (the 1 ms steps since the last call, the inverse dynamics of the command) is
  inside the period, and timed on its own too (read + command). Baseline in the same run,
  right after each: the same loop on the ideal driver (the clock's and the machine's jitter).
* **Tracking.** Every order of one to three flavors from the compact menu (3 + 9 + 27 = 39),
  planned and streamed at 100 Hz on a ManualClock (the physics in lock step): per joint the
  largest |q − q_ref| at the readings, of the simulated state and of the 4096-tick reading,
  against ``conebot simulate``'s 1 kHz replay of the same plans (the same servo model with the
  exact q̈), and every fault any reading reported.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import platform
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from conebot.config import load_cell
from conebot.dynamics.feasibility import payload_schedule
from conebot.model.cell import Cell
from conebot.planning import plan_order
from conebot.robot import IdealDriver, ManualClock, WallClock
from conebot.robot.mujoco import MujocoDriver
from conebot.sim import simulate
from conebot.trajectory.plan import Plan


def jitter(
    cell: Cell, plan: Plan, rate_hz: float, seconds: float, backend: str = "mujoco"
) -> dict[str, object]:
    """Periods between successive commands of a real-time loop at ``rate_hz`` [ms]."""
    c = replace(cell, driver=replace(cell.driver, rate_hz=rate_hz))
    kind = MujocoDriver if backend == "mujoco" else IdealDriver
    clock = WallClock()
    n = min(math.floor(seconds * rate_hz), math.floor(plan.cycle_time_s * rate_hz))
    t = np.arange(n) / rate_hz
    q, qd, _, _ = plan.evaluate(t)
    stamps, work = np.empty(n), np.empty(n)
    with kind(c, clock=clock, q0=q[0]) as d:
        d.hold()
        t0 = clock.now() + 0.05
        for k in range(n):
            clock.sleep_until(t0 + t[k])
            w = time.perf_counter()
            d.read()
            nxt = min(k + 1, n - 1)  # a set point is where the arm is to be a period later
            d.command(q[nxt], qd[nxt])
            stamps[k] = time.perf_counter()
            work[k] = stamps[k] - w
    per = np.diff(stamps) * 1e3
    return {
        "backend": backend,
        "rate_hz": rate_hz,
        "cycles": n,
        "p50_ms": float(np.percentile(per, 50)),
        "p99_ms": float(np.percentile(per, 99)),
        "max_ms": float(per.max()),
        "overruns": int(np.sum(per > 1.5e3 / rate_hz)),
        "work_p50_ms": float(np.percentile(work, 50) * 1e3),
        "work_p99_ms": float(np.percentile(work, 99) * 1e3),
    }


def stream(cell: Cell, plan: Plan) -> tuple[np.ndarray, np.ndarray, set[str], float]:
    """(true, read) per-joint max |q − q_ref| [rad], fault kinds, wall seconds of one order."""
    rate = cell.driver.rate_hz
    t = np.arange(math.floor(plan.cycle_time_s * rate) + 1) / rate
    q, qd, _, _ = plan.evaluate(t)
    assert cell.arm.dynamics is not None
    mass = payload_schedule(plan, cell.arm.dynamics.payload, t)
    clock = ManualClock()
    true, read, kinds = np.zeros(4), np.zeros(4), set()
    w0 = time.perf_counter()
    with MujocoDriver(cell, clock=clock, q0=q[0]) as d:
        d.hold()
        for k in range(t.size):
            clock.sleep_until(float(t[k]))
            s = d.read()
            kinds |= {f.kind for f in s.faults}
            read = np.maximum(read, np.abs(s.q - q[k]))
            true = np.maximum(true, np.abs(d.data.qpos - q[k]))  # the state the reading is of
            d.set_payload(float(mass[k]))
            nxt = min(k + 1, t.size - 1)  # a set point is where the arm is to be a period later
            d.command(q[nxt], qd[nxt])
    return true, read, kinds, time.perf_counter() - w0


def tracking(cell: Cell, quick: bool) -> dict[str, object]:
    """Every compact order streamed: the worst tracking per joint, against the replay's."""
    orders = [o for n in (1, 2, 3) for o in itertools.product(cell.menu, repeat=n)]
    if quick:
        orders = orders[::13]
    true, read, replay = np.zeros(4), np.zeros(4), np.zeros(4)
    faults: dict[str, list[str]] = {}
    worst, wall, sim_s = ("", 0.0), 0.0, 0.0
    for order in orders:
        plan = plan_order(list(order), cell)
        t_err, r_err, kinds, w = stream(cell, plan)
        wall += w
        sim_s += plan.cycle_time_s
        true, read = np.maximum(true, t_err), np.maximum(read, r_err)
        replay = np.maximum(replay, simulate(plan, cell, "ff").tracking_error_rad)
        if t_err.max() > worst[1]:
            worst = ("+".join(order), float(t_err.max()))
        for kind in kinds:
            faults.setdefault(kind, []).append("+".join(order))
    deg = [round(math.degrees(x), 4) for x in true]
    return {
        "orders": len(orders),
        "true_deg": deg,
        "read_deg": [round(math.degrees(x), 4) for x in read],
        "replay_deg": [round(math.degrees(x), 4) for x in replay],
        "worst_order": worst[0],
        "faults": faults,
        "wall_s": round(wall, 1),
        "simulated_s": round(sim_s, 1),
    }


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="shorter loops, 3 of the 39 orders")
    ap.add_argument("--only", choices=("jitter", "tracking"), help="one half")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args()
    cell = load_cell("compact")
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    seconds = 3.0 if args.quick else 20.0
    res: dict[str, object] = {
        "machine": f"{platform.machine()}, python {platform.python_version()}"
    }
    if args.only != "tracking":
        res["jitter"] = [
            jitter(cell, plan, r, seconds, b) for r in (100.0, 250.0) for b in ("mujoco", "ideal")
        ]
        for j in res["jitter"]:  # type: ignore[attr-defined]
            print(
                f"{j['backend']} {j['rate_hz']:.0f} Hz, {j['cycles']} cycles: period p50 "
                f"{j['p50_ms']:.3f} "
                f"ms, p99 {j['p99_ms']:.3f} ms, max {j['max_ms']:.3f} ms, {j['overruns']} "
                f"over 1.5 T; read + command p50 {j['work_p50_ms']:.3f} ms, p99 "
                f"{j['work_p99_ms']:.3f} ms"
            )
    if args.only == "jitter":
        return 0 if not args.json else _write(args.json, res)
    tr = res["tracking"] = tracking(cell, args.quick)
    print(
        f"tracking over {tr['orders']} orders ({tr['simulated_s']} s simulated in "  # type: ignore[index]
        f"{tr['wall_s']} s): true {tr['true_deg']}°, read (4096 ticks) {tr['read_deg']}°, "  # type: ignore[index]
        f"replay {tr['replay_deg']}°; worst {tr['worst_order']}; faults {tr['faults']}"
    )  # type: ignore[index]
    return 0 if not args.json else _write(args.json, res)


def _write(path: str, res: dict[str, object]) -> int:
    Path(path).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
