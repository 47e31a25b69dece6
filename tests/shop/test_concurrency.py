"""50 clients post 500 orders with idempotency keys and retries: each stored once, in order."""

from __future__ import annotations

import sqlite3
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.shop.conftest import ShopServer, op
from tests.shop.crashing import TINY

CLIENTS, PER_CLIENT = 50, 10
SERVED = 12
"""Orders the test watches being served, in queue order (serving all 500 takes minutes)."""


@pytest.mark.slow
def test_fifty_clients_five_hundred_orders_with_retries(tmp_path: Path) -> None:
    srv = ShopServer(tmp_path / "shop.sqlite", speed=400, cell=TINY).start()
    try:
        base = httpx.Client(base_url=srv.url, timeout=10)
        assert base.post("/api/operator/pause", headers=op()).status_code == 200
        acked: dict[str, int] = {}
        lock = threading.Lock()
        errors: list[str] = []

        def client(c: int) -> None:
            rng = np.random.default_rng(c)
            with httpx.Client(base_url=srv.url, timeout=10) as h:
                for i in range(PER_CLIENT):
                    key = f"c{c}-o{i}"
                    body = {"flavors": [["vanilla", "chocolate", "mango"][int(rng.integers(3))]]}
                    ids = set()
                    # a retry after a lost answer: the same key sent again (sometimes with a
                    # timeout so short the first answer is lost for real)
                    for attempt in range(1 + int(rng.integers(0, 3))):
                        t = 0.001 if attempt == 0 and rng.random() < 0.2 else 10.0
                        try:
                            r = h.post(
                                "/api/orders",
                                json=body,
                                timeout=t,
                                headers={"Idempotency-Key": key},
                            )
                        except httpx.TimeoutException:
                            continue
                        if r.status_code != 201:
                            errors.append(f"{key}: {r.status_code} {r.text}")
                        ids.add(r.json()["id"])
                    while not ids:  # every one of them answered in the end
                        r = h.post("/api/orders", json=body, headers={"Idempotency-Key": key})
                        ids.add(r.json()["id"])
                    if len(ids) != 1:
                        errors.append(f"{key}: answered with ids {ids}")
                    with lock:
                        acked[key] = ids.pop()

        threads = [threading.Thread(target=client, args=(c,)) for c in range(CLIENTS)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(120)
        assert not errors, errors[:5]
        assert len(acked) == CLIENTS * PER_CLIENT
        with sqlite3.connect(srv.db) as db:
            rows = db.execute("SELECT idem_key, id FROM orders ORDER BY id").fetchall()
        assert len(rows) == CLIENTS * PER_CLIENT  # each stored exactly once
        assert dict(rows) == acked
        # the queue: positions follow the order ids
        queue = base.get("/api/operator/state", headers=op()).json()["queue"]
        pos = [o["position"] for o in queue if o["status"] == "queued"]
        assert pos == list(range(len(pos))) and len(pos) == 200  # the page shows 200
        # served in queue order
        assert base.post("/api/operator/resume", headers=op()).status_code == 200
        t0 = time.monotonic()
        while time.monotonic() - t0 < 90:
            with sqlite3.connect(srv.db) as db:
                done = db.execute("SELECT COUNT(*) FROM orders WHERE status = 'ready'").fetchone()
            if done[0] >= SERVED:
                break
            time.sleep(0.1)
        base.post("/api/operator/pause", headers=op())
        with sqlite3.connect(srv.db) as db:
            started = [
                r[0]
                for r in db.execute(
                    "SELECT order_id FROM events WHERE json_extract(detail, '$.step') = 'planning' "
                    "ORDER BY id"
                )
            ]
            ready = [
                r[0]
                for r in db.execute(
                    "SELECT id FROM orders WHERE status = 'ready' ORDER BY ready_at"
                )
            ]
        assert len(ready) >= SERVED
        assert started[: len(ready)] == ready == list(range(1, len(ready) + 1))
    finally:
        srv.stop()
