"""Sweep benchmarks: safety scenarios per second per core, and Dask's speed-up from 1 to 2 workers.

Usage:  python benchmarks/bench_sweep.py [--scenarios M] [--repeats R] [--json FILE]

* **Per core.** M scenarios of the compact cell's three-flavor order with 4 people, serially
  in this process (one core): scenarios/s, the median of R runs and their spread.
* **Process pool 1 → 2.** The same sweep on a local pool of two processes, interleaved with
  the in-process runs: the speed-up the machine itself allows (Dask's reference).
* **Dask 1 → 2 workers.** Two real clusters on 127.0.0.1, one with one worker and one with two
  (each ``dask worker --nthreads 1``); both warmed up, then the same M-scenario sweep runs on
  each, interleaved (1, 2, 1, 2, …) R times; the speed-up is the ratio of medians (and of each
  interleaved pair, for the spread). The results are compared bit for bit with the serial run.
* 10⁵ scenarios' local wall time is *extrapolated* from the measured rate (not run).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

import conebot
from conebot.sweep import dask_executor, process_runner, safety_sweep

ORDER = ("vanilla", "chocolate", "mango")
K = 4
SEED = 7


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _cluster(n: int) -> tuple[str, list[subprocess.Popen[bytes]]]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(conebot.__file__).parents[1]), env.get("PYTHONPATH", "")]
    )
    port = _port()
    addr = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    quiet = subprocess.DEVNULL
    procs = [
        subprocess.Popen(
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=env,
            stdout=quiet,
            stderr=quiet,
        )
    ]
    procs += [
        subprocess.Popen(
            [*dask, "worker", addr, "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"],
            env=env,
            stdout=quiet,
            stderr=quiet,
        )
        for _ in range(n)
    ]
    from distributed import Client

    deadline = time.monotonic() + 120
    while True:
        try:
            with Client(addr, timeout=5) as c:
                c.wait_for_workers(n, timeout=60)
            return addr, procs
        except (OSError, TimeoutError):
            if time.monotonic() > deadline:
                raise
            time.sleep(0.5)


def bench_sweep(m: int, repeats: int) -> dict[str, object]:
    cell = conebot.load_cell("compact")
    plan = conebot.plan_order(ORDER, cell)
    serial_s, pool_s = [], []
    ref = None
    pool = process_runner(2)
    safety_sweep(cell, [plan], 16, K, SEED, pool)  # warm-up: the workers import conebot
    for _ in range(repeats):  # in-process and a local pool of 2, interleaved
        t = time.perf_counter()
        ref = safety_sweep(cell, [plan], m, K, SEED)
        serial_s.append(time.perf_counter() - t)
        t = time.perf_counter()
        safety_sweep(cell, [plan], m, K, SEED, pool)
        pool_s.append(time.perf_counter() - t)
    pool.shutdown()
    per_core = [m / s for s in serial_s]
    clusters = {n: _cluster(n) for n in (1, 2)}
    times: dict[int, list[float]] = {1: [], 2: []}
    identical = True
    try:
        runners = {n: dask_executor(addr) for n, (addr, _) in clusters.items()}
        for n in (1, 2):  # warm-up: workers import conebot and scipy once
            safety_sweep(cell, [plan], n, K, SEED, runners[n])
        for _ in range(repeats):
            for n in (1, 2):
                t = time.perf_counter()
                got = safety_sweep(cell, [plan], m, K, SEED, runners[n])
                times[n].append(time.perf_counter() - t)
                identical &= ref is not None and got.results == ref.results
        for r in runners.values():
            r.shutdown()
    finally:
        for _, procs in clusters.values():
            for p in procs:
                p.kill()
                p.wait()
    pairs = [a / b for a, b in zip(times[1], times[2], strict=True)]
    rate = statistics.median(per_core)
    return {
        "machine": f"{os.cpu_count()} cores",
        "scenario": f"compact, {' '.join(ORDER)}, {K} people, cycle {plan.cycle_time_s:.3f} s",
        "scenarios_per_run": m,
        "serial_s": serial_s,
        "scenarios_per_s_per_core_median": rate,
        "scenarios_per_s_per_core_range": [min(per_core), max(per_core)],
        "pool_2_processes_s": pool_s,
        "pool_speedup_1_to_2_median": statistics.median(serial_s) / statistics.median(pool_s),
        "dask_1_worker_s": times[1],
        "dask_2_workers_s": times[2],
        "speedup_1_to_2_median": statistics.median(times[1]) / statistics.median(times[2]),
        "speedup_pairs": pairs,
        "identical_to_serial": identical,
        "extrapolated_1e5_wall_s_on_all_cores": 1e5 / (rate * (os.cpu_count() or 1)),
    }


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--scenarios", type=int, default=16, help="scenarios per run (default 16)")
    ap.add_argument("--repeats", type=int, default=3, help="interleaved repeats (default 3)")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args()
    res = bench_sweep(args.scenarios, args.repeats)
    text = json.dumps(res, indent=2)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
