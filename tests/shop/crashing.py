"""SIGKILL the shop at random moments and check what it acknowledged (tests and the soak).

Each cycle starts ``conebot shop`` on the same SQLite file, retries the orders whose answer
was lost in the last crash (same Idempotency-Key, as a real client does), posts new ones from
a client thread, and kills the server with SIGKILL after a random delay. At the end a last
server drains the queue. The checks read the database file directly.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np

from tests.shop.conftest import ShopServer

TINY = str(Path(__file__).parent / "data" / "tiny.toml")
FLAVORS = ("vanilla", "chocolate", "mango")
PER_CYCLE = 2
"""New orders posted per cycle."""
MAX_KILL_DELAY_S = 0.8
"""The kill comes uniformly within this long after the server answered [s]."""


@dataclass
class CrashLog:
    acked: dict[str, int] = field(default_factory=dict)  # key → order id from a 201
    bodies: dict[str, list[str]] = field(default_factory=dict)  # key → flavors posted
    pending: list[str] = field(default_factory=list)  # posted, answer not seen
    preparing_at_kill: set[int] = field(default_factory=set)
    cycles: int = 0


def _post(client: httpx.Client, log: CrashLog, key: str) -> bool:
    try:
        r = client.post(
            "/api/orders", json={"flavors": log.bodies[key]}, headers={"Idempotency-Key": key}
        )
    except httpx.TransportError:
        return False
    if r.status_code != 201:
        raise AssertionError(f"{key}: {r.status_code} {r.text}")
    oid = r.json()["id"]
    assert log.acked.setdefault(key, oid) == oid, f"{key} answered with two order ids"
    if key in log.pending:
        log.pending.remove(key)
    return True


def run_cycles(db: Path, cycles: int, seed: int, speed: float = 50.0) -> CrashLog:
    """``cycles`` start–post–SIGKILL cycles on ``db``, then a draining run (see module doc)."""
    rng = np.random.default_rng(seed)
    log = CrashLog()
    n = 0
    for _ in range(cycles):
        srv = ShopServer(db, speed=speed, cell=TINY).start()
        stop = threading.Event()
        client = httpx.Client(base_url=srv.url, timeout=5.0)
        for key in list(log.pending):  # the answers lost in the last crash: retry
            _post(client, log, key)

        def poster(
            k0: int, count: int, client: httpx.Client = client, stop: threading.Event = stop
        ) -> None:
            for i in range(count):
                if stop.is_set():
                    return
                key = f"crash-{k0 + i}"
                log.pending.append(key)
                if not _post(client, log, key):
                    return
                time.sleep(0.02)

        for i in range(PER_CYCLE):
            log.bodies[f"crash-{n + i}"] = [str(f) for f in rng.choice(FLAVORS, rng.integers(1, 4))]
        th = threading.Thread(target=poster, args=(n, PER_CYCLE), daemon=True)
        n += PER_CYCLE
        th.start()
        time.sleep(float(rng.uniform(0.0, MAX_KILL_DELAY_S)))
        srv.kill()
        stop.set()
        th.join(10)
        client.close()
        with sqlite3.connect(db) as con:
            log.preparing_at_kill |= {
                r[0] for r in con.execute("SELECT id FROM orders WHERE status = 'preparing'")
            }
        log.cycles += 1
    srv = ShopServer(db, speed=speed, cell=TINY).start()
    try:
        with httpx.Client(base_url=srv.url, timeout=5.0) as client:
            for key in list(log.pending):
                assert _post(client, log, key)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 120:
                with sqlite3.connect(db) as con:
                    left = con.execute(
                        "SELECT COUNT(*) FROM orders WHERE status IN ('queued', 'preparing')"
                    ).fetchone()[0]
                if left == 0:
                    break
                time.sleep(0.1)
    finally:
        srv.kill()
    return log


def check(db: Path, log: CrashLog) -> dict[str, int]:
    """Every acknowledged order exactly once with its body; interrupted ones marked; the queue
    served in order. Returns counts by status."""
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT id, idem_key, flavors, status, reason FROM orders").fetchall()
        prep = [
            r[0]
            for r in con.execute(
                "SELECT order_id FROM events WHERE kind = 'status' "
                "AND json_extract(detail, '$.status') = 'preparing' "
                "AND json_extract(detail, '$.step') = 'planning' "
                "ORDER BY id"
            )
        ]
    by_key: dict[str, list[tuple[int, list[str], str, str]]] = {}
    for oid, key, fl, st, why in rows:
        by_key.setdefault(key, []).append((oid, json.loads(fl), st, why))
    assert not log.pending, f"orders never acknowledged: {log.pending}"
    for key, oid in log.acked.items():
        got = by_key.get(key, [])
        assert len(got) == 1, f"{key}: stored {len(got)} times"
        assert got[0][0] == oid and got[0][1] == log.bodies[key], (key, got, oid)
    assert set(by_key) <= set(log.bodies)  # nothing stored that nobody posted
    status = {oid: st for oid, _, _, st, _ in rows}
    for oid in log.preparing_at_kill:
        assert status[oid] == "interrupted", (oid, status[oid])
    for oid, _, _, st, why in rows:
        assert st in ("ready", "interrupted"), (oid, st)
        if st == "interrupted":
            assert "half-made cone is not resumed" in why
    assert prep == sorted(prep) and len(prep) == len(set(prep)), prep  # queue order, once each
    counts: dict[str, int] = {}
    for st in status.values():
        counts[st] = counts.get(st, 0) + 1
    return counts
