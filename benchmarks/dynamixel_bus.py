"""Dynamixel bus benchmarks on the Protocol 2.0 emulator (tests/robot/dxl_emulator.py).

Usage:  python benchmarks/dynamixel_bus.py [--quick] [--emulator thread|process] [--json FILE]

* round trip: one control cycle's bus traffic, a Sync Read of the feedback block of four
  servos and a Sync Write of their goal positions — through :class:`DynamixelDriver`
  (``read()`` + ``command()``: conversion, checks, the alert bit) and, as the baseline in the
  same run, the bare SDK (``GroupSyncRead.txRxPacket`` + ``GroupSyncWrite.txPacket``);
* loop period jitter at 100 and 250 Hz: a read → command loop paced by a
  :class:`~conebot.robot.clock.WallClock`; each cycle's start against its due time.

The emulator answers at once (no return delay, no USB latency timer): these numbers are the
host's share of a cycle, a floor under what a real bus at 1 Mbit/s adds (about 0.5 ms of
wire time for these packets, plus up to the adapter's latency timer). ``--emulator thread``
runs it in this process (it competes for the GIL), ``process`` in a child process.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import platform
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT))

import dynamixel_sdk as sdk  # noqa: E402

from conebot.config import load_cell  # noqa: E402
from conebot.robot.clock import WallClock  # noqa: E402
from conebot.robot.dynamixel import DynamixelDriver  # noqa: E402
from tests.robot.dxl_emulator import Bus  # noqa: E402

IDS = [1, 2, 3, 4]
MODELS = {1: 1120, 2: 1120, 3: 1120, 4: 1020}


def _serve(conn: Any) -> None:
    """Child process: a bus on a pty until the parent says stop."""
    with Bus(IDS, MODELS) as bus:
        conn.send(bus.port)
        conn.recv()


@contextmanager
def emulator(where: str) -> Iterator[str]:
    """The port of an emulated bus, in this process or in a child."""
    if where == "thread":
        with Bus(IDS, MODELS) as bus:
            yield bus.port
        return
    parent, child = mp.Pipe()
    proc = mp.get_context("fork").Process(target=_serve, args=(child,), daemon=True)
    proc.start()
    try:
        yield parent.recv()
    finally:
        parent.send("stop")
        proc.join(5)


def _stats(samples_s: list[float]) -> dict[str, float]:
    a = np.sort(np.array(samples_s)) * 1e3
    return {
        "p50_ms": float(np.percentile(a, 50)),
        "p99_ms": float(np.percentile(a, 99)),
        "max_ms": float(a[-1]),
        "n": len(a),
    }


def round_trip(port: str, n: int) -> dict[str, dict[str, float]]:
    """Driver read + command vs the bare SDK's sync read + sync write, interleaved."""
    cell = load_cell("compact")
    q = cell.station("cone").q
    out: dict[str, list[float]] = {"driver": [], "sdk": []}
    with DynamixelDriver(cell, port) as d:
        d.hold()
        gsr = sdk.GroupSyncRead(d._port, d._ph, 126, 10)
        gsw = sdk.GroupSyncWrite(d._port, d._ph, 116, 4)
        for sid in IDS:
            gsr.addParam(sid)
        ticks = [round(2048 + float(x) * 4096 / (2 * np.pi)) for x in q]

        def bare() -> None:
            gsr.txRxPacket()
            gsw.clearParam()
            for sid, tk in zip(IDS, ticks, strict=True):
                gsw.addParam(sid, list(tk.to_bytes(4, "little")))
            gsw.txPacket()

        cases: dict[str, Callable[[], object]] = {
            "driver": lambda: (d.read(), d.command(q, np.zeros(4))),
            "sdk": bare,
        }
        for _ in range(20):  # warm up
            for f in cases.values():
                f()
        for _ in range(n):
            for name, f in cases.items():
                t0 = time.perf_counter()
                f()
                out[name].append(time.perf_counter() - t0)
                time.sleep(0.002)  # a cycle's idle time: the bus is quiet between cycles
        d.release()
    return {name: _stats(s) for name, s in out.items()}


def jitter(port: str, rate_hz: float, seconds: float) -> dict[str, float]:
    """A read → command loop at rate_hz on a wall clock: lateness of each cycle's start."""
    cell = load_cell("compact")
    q = cell.station("cone").q
    clock = WallClock()
    period = 1.0 / rate_hz
    late, work = [], []
    with DynamixelDriver(cell, port, clock=clock) as d:
        d.hold()
        t0 = clock.now() + 0.05
        for k in range(int(seconds * rate_hz)):
            due = t0 + k * period
            clock.sleep_until(due)
            start = clock.now()
            late.append(start - due)
            d.read()
            d.command(q, np.zeros(4))
            work.append(clock.now() - start)
        d.release()
    s, w = _stats(late), _stats(work)
    return {
        "rate_hz": rate_hz,
        "late_p50_ms": s["p50_ms"],
        "late_p99_ms": s["p99_ms"],
        "late_max_ms": s["max_ms"],
        "cycles": s["n"],
        "overruns": sum(x > period for x in work),
        "work_p50_ms": w["p50_ms"],
        "work_p99_ms": w["p99_ms"],
    }


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="fewer samples, shorter loops")
    ap.add_argument("--emulator", choices=("thread", "process"), default="process")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args()
    n, seconds = (200, 2.0) if args.quick else (1000, 10.0)
    res: dict[str, Any] = {
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
        "emulator": args.emulator,
    }
    with emulator(args.emulator) as port:
        res["round_trip"] = round_trip(port, n)
        res["jitter"] = [jitter(port, hz, seconds) for hz in (100.0, 250.0)]
    for name, s in res["round_trip"].items():
        print(
            f"sync read + sync write, {name}: p50 {s['p50_ms']:.3f} ms, p99 "
            f"{s['p99_ms']:.3f} ms, max {s['max_ms']:.3f} ms ({s['n']} cycles)"
        )
    for j in res["jitter"]:
        print(
            f"loop at {j['rate_hz']:.0f} Hz: start late by p50 {j['late_p50_ms']:.3f} ms, "
            f"p99 {j['late_p99_ms']:.3f} ms, max {j['late_max_ms']:.3f} ms; work p50 "
            f"{j['work_p50_ms']:.3f} ms, p99 {j['work_p99_ms']:.3f} ms, {j['overruns']} "
            f"overruns in {j['cycles']} cycles"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
