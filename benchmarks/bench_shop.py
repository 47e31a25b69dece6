"""Shop benchmarks: order intake under 50 concurrent clients, status-stream latency, executor
overhead per tick. A real ``conebot shop`` (uvicorn) on 127.0.0.1 and a real SQLite file.

Usage:  python benchmarks/bench_shop.py [--quick] [--json FILE]

Baselines measured in the same run: ``GET /api/health`` under the same 50 clients (the web
stack's floor; POST adds validation and a synchronous=FULL commit), and a bare loop of
:meth:`SsmMonitor.step` (the executor's overhead is what it adds per tick). Goals from the
issue: POST p95 ≤ 50 ms, status-stream latency ≤ 200 ms.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import platform
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT))

import httpx  # noqa: E402

from conebot.config import load_cell  # noqa: E402
from conebot.planning import plan_order  # noqa: E402
from conebot.safety.ssm import SsmMonitor  # noqa: E402
from tests.shop.conftest import ShopServer, op  # noqa: E402
from tests.shop.crashing import TINY  # noqa: E402

CLIENTS = 50


async def _clients(
    url: str, n_per: int, post: bool, tag: str, period_s: float | None
) -> tuple[list[float], float]:
    """50 clients in one event loop; each sends n_per requests, back to back (period None:
    saturation) or one every period_s from a random phase (an offered load). Returns the
    latencies [s] and the wall time."""
    lat: list[float] = []
    rng = np.random.default_rng(0)
    phases = rng.uniform(0, period_s or 0.0, CLIENTS)

    async def client(c: int) -> None:
        async with httpx.AsyncClient(base_url=url, timeout=60) as h:
            t_start = time.perf_counter() + phases[c]
            for i in range(n_per):
                if period_s is not None:
                    await asyncio.sleep(max(0.0, t_start + i * period_s - time.perf_counter()))
                t0 = time.perf_counter()
                if post:
                    r = await h.post(
                        "/api/orders",
                        json={"flavors": ["vanilla"]},
                        headers={"Idempotency-Key": f"{tag}-{c}-{i}"},
                    )
                    assert r.status_code == 201, r.text
                else:
                    assert (await h.get("/api/health")).status_code == 200
                lat.append(time.perf_counter() - t0)

    t0 = time.perf_counter()
    await asyncio.gather(*(client(c) for c in range(CLIENTS)))
    return lat, time.perf_counter() - t0


def _pct(v: list[float]) -> dict[str, float]:
    a = np.array(v) * 1e3
    return {
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "p99": float(np.percentile(a, 99)),
        "n": len(v),
    }


def bench_intake(srv: ShopServer, n_per: int, rounds: int) -> dict[str, object]:
    """Interleaved rounds: GET (baseline) then POST, 50 clients, saturated and at an offered
    50 orders/s (each client one a second); the arm paused, then (last) running."""
    base = httpx.Client(base_url=srv.url, timeout=30)
    base.post("/api/operator/pause", headers=op())
    out: dict[str, list[float]] = {
        k: [] for k in ("get_sat", "post_sat", "get_50", "post_50", "post_50_running")
    }
    rates = []
    for k in range(rounds):
        out["get_sat"] += asyncio.run(_clients(srv.url, n_per, False, "", None))[0]
        lat, wall = asyncio.run(_clients(srv.url, n_per, True, f"s{k}", None))
        out["post_sat"] += lat
        rates.append(len(lat) / wall)
        out["get_50"] += asyncio.run(_clients(srv.url, n_per, False, "", 1.0))[0]
        out["post_50"] += asyncio.run(_clients(srv.url, n_per, True, f"o{k}", 1.0))[0]
    base.post("/api/operator/resume", headers=op())
    out["post_50_running"] += asyncio.run(_clients(srv.url, n_per, True, "run", 1.0))[0]
    res: dict[str, object] = {
        "orders_per_s_median": float(np.median(rates)),
        "orders_per_s_spread": [float(min(rates)), float(max(rates))],
    }
    res.update({k: _pct(v) for k, v in out.items()})
    return res


def bench_stream(srv: ShopServer, n: int) -> dict[str, object]:
    """State change (server clock) → SSE event parsed by a client (same clock), for n orders
    cancelled one by one while the arm is paused."""
    h = httpx.Client(base_url=srv.url, timeout=30)
    h.post("/api/operator/pause", headers=op())
    lat = []
    for _ in range(n):
        oid = h.post("/api/orders", json={"flavors": ["mango"]}).json()["id"]
        got: dict[str, float] = {}
        ready = threading.Event()

        def listen(
            oid: int = oid, got: dict[str, float] = got, ready: threading.Event = ready
        ) -> None:
            with httpx.stream("GET", f"{srv.url}/api/orders/{oid}/events", timeout=30) as r:
                for line in r.iter_lines():
                    if line.startswith("data: "):
                        d = json.loads(line[6:])
                        if d["status"] == "queued":
                            ready.set()
                        if d["status"] == "cancelled":
                            got["t"] = time.time()
                            got["changed"] = d["finished_at"]
                            return

        th = threading.Thread(target=listen)
        th.start()
        ready.wait(10)
        h.post(f"/api/orders/{oid}/cancel", headers=op())
        th.join(10)
        lat.append(got["t"] - got["changed"])
    a = np.array(lat) * 1e3
    return {
        "p50_ms": float(np.median(a)),
        "p95_ms": float(np.percentile(a, 95)),
        "max_ms": float(a.max()),
        "n": n,
    }


def bench_executor(repeat: int) -> dict[str, object]:
    """Executor wall time per tick at speed 1000 (never sleeps) vs a bare SsmMonitor loop."""
    from conebot.shop.service import Shop

    cell = load_cell(TINY)
    plan = plan_order(["vanilla", "mango"], cell)
    ticks = plan.cycle_time_s / cell.ssm.tick_s
    bare, full = [], []
    for _ in range(repeat):  # interleaved
        mon, t = SsmMonitor(plan, cell), 0.0
        t0 = time.perf_counter()
        while not mon.done:
            mon.step(t)
            t += cell.ssm.tick_s
        bare.append((time.perf_counter() - t0) / ticks)
        with tempfile.TemporaryDirectory() as d:
            shop = Shop(cell, Path(d) / "s.sqlite", speed=1000.0)
            shop.planner.plan(("vanilla", "mango"))
            shop.start()
            view, _ = shop.submit({"flavors": ["vanilla", "mango"]}, None)
            while shop.store.get(view["id"]).status != "ready" or shop.executor.current:
                time.sleep(0.001)
            o = shop.store.get(view["id"])
            shop.close()
        full.append(((o.ready_at or 0) - (o.started_at or 0)) / ticks)
    return {
        "bare_step_us": float(np.median(bare)) * 1e6,
        "executor_tick_us_to_ready": float(np.median(full)) * 1e6,
        "spread_bare": [min(bare) * 1e6, max(bare) * 1e6],
        "spread_executor": [min(full) * 1e6, max(full) * 1e6],
    }


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--quick", action="store_true", help="fewer requests and repeats")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    args = ap.parse_args()
    n_per, rounds, n_stream, rep = (4, 2, 20, 3) if args.quick else (10, 3, 50, 5)
    with tempfile.TemporaryDirectory() as d:
        srv = ShopServer(Path(d) / "bench.sqlite", speed=1.0, cell=TINY).start()  # real time
        try:
            intake = bench_intake(srv, n_per, rounds)
            stream = bench_stream(srv, n_stream)
        finally:
            srv.stop()
    ex = bench_executor(rep)
    res = {
        "intake": intake,
        "stream": stream,
        "executor": ex,
        "machine": f"{platform.machine()}, python {platform.python_version()}",
    }
    print(json.dumps(res, indent=1))
    for kind in ("sat", "50"):
        p, g = intake[f"post_{kind}"], intake[f"get_{kind}"]
        what = "saturating" if kind == "sat" else "offering 50 orders/s"
        print(
            f"POST /api/orders, {CLIENTS} clients {what}: p50 {p['p50']:.1f} ms, "  # type: ignore[index]
            f"p95 {p['p95']:.1f} ms, p99 {p['p99']:.1f} ms (baseline GET /api/health: "  # type: ignore[index]
            f"p50 {g['p50']:.1f} ms, p95 {g['p95']:.1f} ms)"
        )  # type: ignore[index]
    r = intake["post_50_running"]
    print(
        f"  with the arm running: p95 {r['p95']:.1f} ms; saturated throughput "  # type: ignore[index]
        f"{intake['orders_per_s_median']:.0f} orders/s (goal p95 ≤ 50 ms)"
    )
    print(
        f"status stream: p50 {stream['p50_ms']:.1f} ms, p95 {stream['p95_ms']:.1f} ms "
        "(goal ≤ 200 ms)"
    )
    print(
        f"executor: {ex['executor_tick_us_to_ready']:.1f} µs per tick vs bare "
        f"SsmMonitor.step {ex['bare_step_us']:.1f} µs"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
