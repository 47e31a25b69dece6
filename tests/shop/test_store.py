"""The repository on a real SQLite file: group commit, idempotency, recovery, transitions."""

from __future__ import annotations

import os
import sqlite3
import threading
from pathlib import Path

import pytest

from conebot.errors import InputError
from conebot.shop.database import check_database
from conebot.shop.store import IdempotencyConflictError, SqliteStore


def test_concurrent_creates_share_commits_and_keep_keys_unique(tmp_path: Path) -> None:
    store = SqliteStore(tmp_path / "s.sqlite")
    results: list[tuple[int, bool] | str] = []
    lock = threading.Lock()

    def worker(i: int) -> None:
        key = f"k{i % 20}"  # 5 threads per key
        body = "same" if i % 40 < 20 else "other"  # half of them a different body
        try:
            o, created = store.create_order(key, body, ("vanilla",), f"n{i}", float(i))
            with lock:
                results.append((o.id, created))
        except IdempotencyConflictError as exc:
            with lock:
                results.append(str(exc))

    threads = [threading.Thread(target=worker, args=(i,)) for i in range(100)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    created = [r for r in results if isinstance(r, tuple) and r[1]]
    assert len(created) == 20  # one order per key
    with sqlite3.connect(tmp_path / "s.sqlite") as db:
        n, keys = db.execute("SELECT COUNT(*), COUNT(DISTINCT idem_key) FROM orders").fetchone()
        assert n == keys == 20
        ev = db.execute("SELECT COUNT(*) FROM events WHERE kind = 'status'").fetchone()[0]
        assert ev == 20
    conflicts = [r for r in results if isinstance(r, str)]
    assert all("different body" in c for c in conflicts)
    assert len(conflicts) + len([r for r in results if isinstance(r, tuple)]) == 100


def test_recover_marks_only_preparing_orders_interrupted(tmp_path: Path) -> None:
    store = SqliteStore(tmp_path / "s.sqlite")
    a, _ = store.create_order(None, "h", ("vanilla",), "", 1.0)
    b, _ = store.create_order(None, "h", ("mango",), "", 2.0)
    c, _ = store.create_order(None, "h", ("mango",), "", 3.0)
    assert store.transition(a.id, ("queued",), "preparing", 4.0, step="cone")
    assert store.transition(b.id, ("queued",), "preparing", 4.0)
    assert store.transition(b.id, ("preparing",), "ready", 5.0)
    assert not store.transition(b.id, ("queued",), "preparing", 6.0)  # compare-and-set
    store.close()
    again = SqliteStore(tmp_path / "s.sqlite")  # as after a crash
    assert again.recover(7.0) == [a.id]
    got = {o.id: o.status for o in again.orders()}
    assert got == {a.id: "interrupted", b.id: "ready", c.id: "queued"}
    assert again.next_queued().id == c.id  # type: ignore[union-attr]
    assert again.position(c.id) == 0
    with pytest.raises(IdempotencyConflictError):
        again.create_order("x", "h1", ("vanilla",), "", 8.0)
        again.create_order("x", "h2", ("vanilla",), "", 8.0)


def test_only_a_database_an_empty_file_or_nothing_is_opened(tmp_path: Path) -> None:
    empty = tmp_path / "empty.sqlite"
    empty.touch()
    for path in (tmp_path / "new.sqlite", empty):  # both become a database with the schema
        SqliteStore(path).close()
        with sqlite3.connect(path) as db:
            assert db.execute("SELECT value FROM meta WHERE key = 'schema'").fetchone() == ("1",)
    check_database(empty)  # now a real database
    text = tmp_path / "orders.csv"
    text.write_text("id,flavors\n")
    with pytest.raises(
        InputError,
        match=r"orders\.csv: not an SQLite database: starts with "
        "'id,flavors",
    ):
        SqliteStore(text)
    assert text.read_text() == "id,flavors\n"
    fifo = tmp_path / "pipe.sqlite"
    os.mkfifo(fifo)  # never opened: reading it would wait for a writer
    with pytest.raises(InputError, match=r"pipe\.sqlite: not an SQLite database: it is a FIFO"):
        SqliteStore(fifo)
