"""The shop's SQLite database file: what a file must be before the store opens it
(:func:`check_database`), the schema created in it, and how an ``orders`` row reads back as
an :class:`~conebot.shop.orders.Order` (the store itself: :mod:`conebot.shop.store`)."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path
from typing import Any

from conebot._files import file_kind
from conebot.errors import InputError
from conebot.shop.orders import Order

SQLITE_HEADER = b"SQLite format 3\x00"
"""The first 16 bytes of every SQLite database file."""


def check_database(path: str | Path) -> None:
    """Refuse ``path`` unless it is nothing yet, an empty file or an SQLite database.

    Only the first 16 bytes are read, so a file that is something else is left exactly as it
    was (SQLite itself would fail later, after opening it for writing).

    Raises:
        InputError: Naming the path and what it is instead (its first bytes, or its kind).

    Example:
        >>> import tempfile, pathlib
        >>> notes = pathlib.Path(tempfile.mkdtemp()) / "notes.txt"
        >>> _ = notes.write_text("shopping: cones")
        >>> check_database(notes)
        Traceback (most recent call last):
        ...
        conebot.errors.InputError: ...: not an SQLite database: starts with 'shopping: cones'
    """
    p = Path(path)
    try:
        st = os.stat(p)
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"{p}: not an SQLite database: it is {file_kind(st.st_mode)}")
        with p.open("rb") as f:
            head = f.read(len(SQLITE_HEADER))
    except FileNotFoundError:
        return  # a new database
    except OSError as exc:
        raise InputError(f"{p}: cannot read ({exc.strerror or exc})") from None
    if head and head != SQLITE_HEADER:
        shown = head.decode("utf-8", "backslashreplace")
        raise InputError(f"{p}: not an SQLite database: starts with {shown!r}")


SCHEMA_VERSION = 1
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS orders(
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    idem_key TEXT UNIQUE,
    body_hash TEXT NOT NULL,
    flavors TEXT NOT NULL,
    name TEXT NOT NULL,
    status TEXT NOT NULL,
    step TEXT NOT NULL DEFAULT '',
    reason TEXT NOT NULL DEFAULT '',
    created_at REAL NOT NULL,
    started_at REAL,
    ready_at REAL,
    finished_at REAL,
    cycle_s REAL,
    delay_s REAL,
    ssm_stops INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX IF NOT EXISTS orders_status ON orders(status, id);
CREATE TABLE IF NOT EXISTS events(
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    t REAL NOT NULL,
    order_id INTEGER,
    kind TEXT NOT NULL,
    detail TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS events_order ON events(order_id, id);
CREATE TABLE IF NOT EXISTS cycle_times(
    cell TEXT NOT NULL, flavors TEXT NOT NULL, cycle_s REAL NOT NULL,
    PRIMARY KEY(cell, flavors)
);
"""


_COLUMNS = (
    "id, flavors, name, status, step, reason, created_at, started_at, ready_at, "
    "finished_at, cycle_s, delay_s, ssm_stops"
)


def _order(row: tuple[Any, ...]) -> Order:
    return Order(row[0], tuple(json.loads(row[1])), *row[2:])
