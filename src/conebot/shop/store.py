"""The shop's repository: orders, their event log and known cycle times, in SQLite.

Everything the shop must not forget goes through :class:`SqliteStore`, one small class whose
methods are the whole storage contract (:class:`Store` names it, so a server database can
follow). SQLite runs in WAL mode with ``synchronous=FULL``: a transaction that returned is
on disk, so an order acknowledged with 201 survives a power cut or SIGKILL. Every state change
of an order and the event that records it are written in one transaction.

Order states: ``queued`` → ``preparing`` (with its step) → ``ready`` → ``collected``, or
``cancelled``, ``failed`` (with a reason) or ``interrupted`` (the server died while it was
being prepared; a half-made cone is not resumed).
"""

from __future__ import annotations

import json
import sqlite3
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from conebot.shop.database import _COLUMNS, _SCHEMA, SCHEMA_VERSION, _order, check_database
from conebot.shop.orders import (  # re-exported: the model and the protocol this implements
    STATUSES,
    TERMINAL,
    IdempotencyConflictError,
    Order,
    Store,
)

__all__ = ["STATUSES", "TERMINAL", "IdempotencyConflictError", "Order", "SqliteStore", "Store"]


class _Pending:
    """An order waiting for the next group commit."""

    def __init__(self, args: tuple[str | None, str, tuple[str, ...], str, float]) -> None:
        self.args = args
        self.result: tuple[Order, bool] | None = None
        self.error: BaseException | None = None


class SqliteStore:
    """:class:`Store` on one SQLite file (WAL, ``synchronous=FULL``), safe across threads.

    Args:
        path: The database file (created with its schema if missing).

    Raises:
        InputError: When ``path`` is not an SQLite database
            (:func:`~conebot.shop.database.check_database`).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        check_database(self.path)
        self._db = sqlite3.connect(
            self.path, check_same_thread=False, isolation_level=None, timeout=30.0
        )
        self._lock = threading.Lock()  # the one writer connection
        self._local = threading.local()
        self._queue_lock = threading.Lock()
        self._queue: list[_Pending] = []
        with self._lock:
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute("PRAGMA foreign_keys=ON")
            self._db.executescript(_SCHEMA)
            self._db.execute(
                "INSERT OR IGNORE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),)
            )

    def close(self) -> None:
        """Close the connection."""
        with self._lock:
            self._db.close()

    def _tx(self, sql: list[tuple[str, tuple[Any, ...]]]) -> list[sqlite3.Cursor]:
        """Run statements in one immediate transaction (all or nothing)."""
        out = []
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                out = [self._db.execute(q, a) for q, a in sql]
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
        return out

    def _reader(self) -> sqlite3.Connection:
        """This thread's read connection: WAL readers never wait for the writer's fsync."""
        con: sqlite3.Connection | None = getattr(self._local, "db", None)
        if con is None:
            con = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
            con.execute("PRAGMA query_only=ON")
            self._local.db = con
        return con

    def _one(self, q: str, a: tuple[Any, ...] = ()) -> Any:
        return self._reader().execute(q, a).fetchone()

    def _all(self, q: str, a: tuple[Any, ...] = ()) -> list[Any]:
        return self._reader().execute(q, a).fetchall()

    def create_order(
        self, key: str | None, body_hash: str, flavors: tuple[str, ...], name: str, now: float
    ) -> tuple[Order, bool]:
        """Store a new queued order, or return the one this idempotency key made.

        Concurrent calls share one transaction (group commit): whichever thread gets the
        writer first commits every order waiting, so N orders cost one fsync, not N. Each
        call returns only after the commit that holds its order.

        Returns:
            (order, created): created is False for a replay of the same key and body.

        Raises:
            IdempotencyConflictError: The key was used with a different body.
        """
        req = _Pending((key, body_hash, flavors, name, now))
        with self._queue_lock:
            self._queue.append(req)
        with self._lock:
            if req.result is None and req.error is None:
                with self._queue_lock:
                    batch, self._queue = self._queue, []
                self._commit_batch(batch)
        if req.error is not None:
            raise req.error
        if req.result is None:  # cannot happen: the batch that held it set one or the other
            raise RuntimeError("order lost between batches")
        return req.result

    def _commit_batch(self, batch: list[_Pending]) -> None:
        """One transaction for every waiting order (called with the writer lock held)."""
        self._db.execute("BEGIN IMMEDIATE")
        try:
            out = [self._insert(*r.args) for r in batch]
            self._db.execute("COMMIT")
        except BaseException as exc:
            self._db.execute("ROLLBACK")
            for r in batch:
                r.error = exc
            return
        for r, res in zip(batch, out, strict=True):
            if isinstance(res, IdempotencyConflictError):
                r.error = res
            else:
                r.result = res

    def _insert(
        self, key: str | None, body_hash: str, flavors: tuple[str, ...], name: str, now: float
    ) -> tuple[Order, bool] | IdempotencyConflictError:
        row = (
            None
            if key is None
            else self._db.execute(
                f"SELECT {_COLUMNS}, body_hash FROM orders WHERE idem_key = ?", (key,)
            ).fetchone()
        )
        if row is not None:
            if row[-1] != body_hash:
                return IdempotencyConflictError(
                    f"Idempotency-Key {key!r} was used for order {row[0]} with a different "
                    "body; allowed: the same body, or a new key"
                )
            return _order(row[:-1]), False
        cur = self._db.execute(
            "INSERT INTO orders(idem_key, body_hash, flavors, name, status, created_at) "
            "VALUES (?, ?, ?, ?, 'queued', ?)",
            (key, body_hash, json.dumps(list(flavors)), name, now),
        )
        oid = int(cur.lastrowid or 0)
        self._db.execute(
            "INSERT INTO events(t, order_id, kind, detail) VALUES (?, ?, 'status', ?)",
            (now, oid, json.dumps({"status": "queued"})),
        )
        row = self._db.execute(f"SELECT {_COLUMNS} FROM orders WHERE id = ?", (oid,)).fetchone()
        return _order(row), True

    def get(self, order_id: int) -> Order | None:
        """The order with this id, or None."""
        row = self._one(f"SELECT {_COLUMNS} FROM orders WHERE id = ?", (order_id,))
        return None if row is None else _order(row)

    def orders(self, statuses: Iterable[str] = (), limit: int = 200) -> list[Order]:
        """Orders in queue order (all, or those with one of ``statuses``), at most ``limit``."""
        st = tuple(statuses)
        where = f"WHERE status IN ({','.join('?' * len(st))})" if st else ""
        rows = self._all(f"SELECT {_COLUMNS} FROM orders {where} ORDER BY id LIMIT ?", (*st, limit))
        return [_order(r) for r in rows]

    def next_queued(self) -> Order | None:
        """The oldest queued order, or None."""
        row = self._one(
            f"SELECT {_COLUMNS} FROM orders WHERE status = 'queued' ORDER BY id LIMIT 1"
        )
        return None if row is None else _order(row)

    def position(self, order_id: int) -> int:
        """Orders to be served before this one (queued earlier, or being prepared)."""
        row = self._one(
            "SELECT COUNT(*) FROM orders WHERE (status = 'queued' AND id < ?) "
            "OR (status = 'preparing' AND id != ?)",
            (order_id, order_id),
        )
        return int(row[0])

    def queued_up_to(self, order_id: int) -> dict[tuple[str, ...], int]:
        """How many queued orders with id ≤ ``order_id`` there are of each kind."""
        rows = self._all(
            "SELECT flavors, COUNT(*) FROM orders WHERE status = 'queued' AND "
            "id <= ? GROUP BY flavors",
            (order_id,),
        )
        return {tuple(json.loads(f)): int(n) for f, n in rows}

    def transition(
        self, order_id: int, expect: Iterable[str], status: str, now: float, **fields: Any
    ) -> bool:
        """Move an order to ``status`` if it is in one of ``expect``; log it; atomically.

        Args:
            order_id: The order.
            expect: Statuses it may be in now (compare-and-set: a cancel and the executor
                cannot both win).
            status: The new status (or the same, to change ``step``).
            now: Unix time [s].
            **fields: Other columns to set (step, reason, started_at, cycle_s, …).

        Returns:
            Whether the order was in an expected status (and so changed).
        """
        ex = tuple(expect)
        cols = {"status": status, **fields}
        sets = ", ".join(f"{k} = ?" for k in cols)
        detail = json.dumps(
            {"status": status, **{k: v for k, v in fields.items() if k in ("step", "reason")}}
        )
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                cur = self._db.execute(
                    f"UPDATE orders SET {sets} WHERE id = ? AND status IN "
                    f"({','.join('?' * len(ex))})",
                    (*cols.values(), order_id, *ex),
                )
                if cur.rowcount:
                    self._db.execute(
                        "INSERT INTO events(t, order_id, kind, detail) VALUES (?, ?, 'status', ?)",
                        (now, order_id, detail),
                    )
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
        return bool(cur.rowcount)

    def log(self, kind: str, now: float, order_id: int | None = None, **detail: Any) -> int:
        """Append an event (kind: status, step, ssm, arm, operator, system); returns its id."""
        cur = self._tx(
            [
                (
                    "INSERT INTO events(t, order_id, kind, detail) VALUES (?, ?, ?, ?)",
                    (now, order_id, kind, json.dumps(detail)),
                )
            ]
        )[0]
        return int(cur.lastrowid or 0)

    def events(
        self, after: int = 0, order_id: int | None = None, limit: int = 500
    ) -> list[dict[str, Any]]:
        """Events with id > ``after`` (of one order, or all), oldest first."""
        q = "SELECT id, t, order_id, kind, detail FROM events WHERE id > ?"
        args: tuple[Any, ...] = (after,)
        if order_id is not None:
            q, args = q + " AND order_id = ?", (after, order_id)
        rows = self._all(q + " ORDER BY id LIMIT ?", (*args, limit))
        return [
            {"id": r[0], "t": r[1], "order_id": r[2], "kind": r[3], **json.loads(r[4])}
            for r in rows
        ]

    def last_event_id(self) -> int:
        """The newest event's id (0 if none)."""
        return int(self._one("SELECT COALESCE(MAX(id), 0) FROM events")[0])

    def recover(self, now: float) -> list[int]:
        """After a crash: mark every order that was being prepared ``interrupted``."""
        ids = [r[0] for r in self._all("SELECT id FROM orders WHERE status = 'preparing'")]
        for oid in ids:
            self.transition(
                oid,
                ("preparing",),
                "interrupted",
                now,
                finished_at=now,
                reason="the server stopped while it was being prepared; "
                "a half-made cone is not resumed",
            )
        return ids

    def cycle_time(self, cell: str, flavors: tuple[str, ...]) -> float | None:
        """The planner's cycle time for this order on this cell [s], if known."""
        row = self._one(
            "SELECT cycle_s FROM cycle_times WHERE cell = ? AND flavors = ?",
            (cell, json.dumps(list(flavors))),
        )
        return None if row is None else float(row[0])

    def cycle_times(self, cell: str) -> dict[tuple[str, ...], float]:
        """Every known cycle time on this cell [s], by order."""
        rows = self._all("SELECT flavors, cycle_s FROM cycle_times WHERE cell = ?", (cell,))
        return {tuple(json.loads(f)): float(c) for f, c in rows}

    def put_cycle_time(self, cell: str, flavors: tuple[str, ...], cycle_s: float) -> None:
        """Remember the planner's cycle time for this order on this cell [s]."""
        self._tx(
            [
                (
                    "INSERT OR REPLACE INTO cycle_times VALUES (?, ?, ?)",
                    (cell, json.dumps(list(flavors)), cycle_s),
                )
            ]
        )

    def setting(self, key: str, default: str = "") -> str:
        """A persisted setting (e.g. ``paused``)."""
        row = self._one("SELECT value FROM meta WHERE key = ?", (f"setting.{key}",))
        return default if row is None else str(row[0])

    def put_setting(self, key: str, value: str, now: float) -> None:
        """Persist a setting and log the change."""
        self._tx(
            [
                ("INSERT OR REPLACE INTO meta VALUES (?, ?)", (f"setting.{key}", value)),
                (
                    "INSERT INTO events(t, order_id, kind, detail) VALUES (?, NULL, 'operator', ?)",
                    (now, json.dumps({key: value})),
                ),
            ]
        )
