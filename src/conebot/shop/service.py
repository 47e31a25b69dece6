"""The shop without HTTP: order intake, views with queue position and wait estimate, stats.

:class:`Shop` ties the store, the planner, the people feed and the executor together; the
web layer (:mod:`conebot.shop.api`) only translates HTTP to these calls. :class:`Hub` wakes
the live streams when anything changes (from any thread).
"""

from __future__ import annotations

import asyncio
import hashlib
import json
import math
import threading
import time
from pathlib import Path
from typing import Any

from conebot._lock import ProcessLock, port_lock_path
from conebot.errors import InputError
from conebot.model.cell import Cell
from conebot.robot.clock import PacedClock, WallClock
from conebot.robot.factory import SIMULATED, make_driver
from conebot.robot.ideal import PositionFile
from conebot.shop.executor import Executor
from conebot.shop.models import OrderIn, validated
from conebot.shop.people import PeopleFeed
from conebot.shop.planner import Planner
from conebot.shop.recordings import DEFAULT_KEEP, Recordings
from conebot.shop.store import Order, SqliteStore
from conebot.trajectory import Law

ORDERS_WHERE = "POST /api/orders"


class Hub:
    """Wakes every waiting stream when something changed; :meth:`notify` is thread-safe."""

    def __init__(self) -> None:
        self.loop: asyncio.AbstractEventLoop | None = None
        self._waiters: set[asyncio.Event] = set()
        self._lock = threading.Lock()

    def subscribe(self) -> asyncio.Event:
        """A new event set on every change (call from the event loop)."""
        self.loop = asyncio.get_running_loop()
        ev = asyncio.Event()
        with self._lock:
            self._waiters.add(ev)
        return ev

    def unsubscribe(self, ev: asyncio.Event) -> None:
        """Stop waking ``ev``."""
        with self._lock:
            self._waiters.discard(ev)

    def notify(self) -> None:
        """Wake every subscriber (from any thread)."""
        loop = self.loop
        if loop is None or loop.is_closed():
            return
        with self._lock:
            waiters = list(self._waiters)
        for ev in waiters:
            loop.call_soon_threadsafe(ev.set)


def parse_order_body(
    cell: Cell, body: Any, where: str = ORDERS_WHERE
) -> tuple[tuple[str, ...], str]:
    """Check an order: ``{"flavors": [1–3 menu names, bottom first], "name"?: text}``.

    Args:
        cell: The cell whose menu the flavors must be on.
        body: The parsed JSON (or an :class:`~conebot.shop.models.OrderIn`).
        where: Where it came from, for the error.

    Returns:
        (flavors in lower case, the name as typed, "" if none).

    Raises:
        InputError: Naming the field, the value as posted and what is allowed.
    """
    order = validated(OrderIn, body, where)
    menu = ", ".join(cell.menu)
    out = []
    for i, f in enumerate(order.flavors):
        key = " ".join(f.split()).lower()
        if key not in cell.menu:
            raise InputError.invalid(f"flavors[{i}]", f, menu, where)
        out.append(key)
    return tuple(out), (order.name or "").strip()


class Shop:
    """The whole shop in one process.

    Args:
        cell: The cell (menu, stations, SSM parameters).
        db: The SQLite file.
        speed: Cycle seconds per wall second (> 0).
        law: The time law (None: the planner's default).
        require_people: The arm waits for a fresh people frame before it moves.
        driver: The arm's backend: ``"ideal"``, ``"mujoco"`` or ``"dynamixel"``.
        port: The Dynamixel bus's serial port.
        baud: Its speed (default: the cell's ``[driver] baud``).
        keep_recordings: Flight recordings kept beside the database, one per order (the
            newest; 0: none are made). See :mod:`conebot.shop.recordings`.

    Raises:
        LockedError: Another process holds the database (or the port): one controller per
            arm.
        InputError: A bad speed, driver or port (motors run at speed 1 only).
    """

    def __init__(
        self,
        cell: Cell,
        db: str | Path,
        *,
        speed: float = 1.0,
        law: Law | None = None,
        require_people: bool = False,
        driver: str = "ideal",
        port: str | None = None,
        baud: int | None = None,
        keep_recordings: int = DEFAULT_KEEP,
    ) -> None:
        if not (math.isfinite(speed) and 0 < speed <= 1000):
            raise InputError.invalid("speed", speed, "0 < speed ≤ 1000", "shop")
        if driver not in SIMULATED and speed != 1.0:
            raise InputError.invalid(
                "speed", speed, f"1 (real motors on the {driver} driver run in real time)", "shop"
            )
        self.cell, self.speed = cell, speed
        self.locks = [ProcessLock(f"{db}.lock", f"database {db}")]
        if port:
            self.locks.append(ProcessLock(port_lock_path(port), f"serial port {port}"))
        self.store = SqliteStore(db)
        self.hub = Hub()
        self.planner = Planner(cell, self.store, law)
        self.feed = PeopleFeed(cell.ssm, require_people)
        clock = PacedClock(speed) if driver in SIMULATED else WallClock()
        kept = f"{db}.arm"  # a simulated arm stays where it was across a crash, as a real one
        arm = make_driver(
            driver,
            cell,
            clock,
            port=port,
            baud=baud,
            state_path=kept if driver in SIMULATED else None,
        )
        memory = PositionFile(kept) if driver == "mujoco" else None
        self.recordings = Recordings.beside(db, keep_recordings)
        self.executor = Executor(
            self.store,
            cell,
            self.feed,
            self.planner,
            arm,
            clock,
            notify=self.hub.notify,
            memory=memory,
            recordings=self.recordings,
        )
        self.started_at = time.time()

    def start_driver(self) -> None:
        """Connect the arm's driver and read where the arm is (before serving anything).

        Raises:
            DriverError: The arm cannot be reached.
        """
        self.executor.connect()

    def start(self) -> list[int]:
        """Recover after a crash (returns the orders marked interrupted), read where the arm
        is, then serve (a recovery move first if the arm is not at home).

        Raises:
            DriverError: The arm cannot be reached.
        """
        ids = self.store.recover(time.time())
        self.store.log(
            "system", time.time(), event="start", interrupted=ids, driver=self.executor.driver.name
        )
        self.planner.start()
        self.executor.start()
        return ids

    def close(self) -> None:
        """Stop the executor (the arm holds) and the planner; close the database; unlock."""
        self.executor.close()
        self.planner.close()
        self.store.close()
        for lock in self.locks:
            lock.release()

    def submit(self, body: Any, key: str | None) -> tuple[dict[str, Any], bool]:
        """Validate and store an order (committed before this returns).

        Args:
            body: The order (an :class:`~conebot.shop.models.OrderIn` or its parsed JSON).
            key: The client's ``Idempotency-Key``, or None.

        Returns:
            (the order's view, created): created is False for an idempotent replay.

        Raises:
            InputError: A bad body. IdempotencyConflictError: the key names another body.
        """
        body_in = validated(OrderIn, body, ORDERS_WHERE)
        flavors, name = parse_order_body(self.cell, body_in)
        posted = body_in.model_dump(exclude_unset=True)  # the body as posted: the same hash
        digest = hashlib.sha256(json.dumps(posted, sort_keys=True).encode()).hexdigest()
        order, created = self.store.create_order(key, digest, flavors, name, time.time())
        if created:
            self.executor.wake()
            self.hub.notify()
        return self.view(order), created

    def view(self, order: Order) -> dict[str, Any]:
        """The order with its queue position and estimated ready time (while waiting)."""
        out = order.public()
        if self.recordings.has(order.id):  # the operator's (GET needs the token)
            out["recording"] = f"/api/orders/{order.id}/recording"
        if order.status not in ("queued", "preparing"):
            return out
        snap = self.executor.snapshot()
        ahead_s = 0.0
        basis = "planned"
        if order.status == "queued":
            cur = snap.get("cycle_s")
            if snap.get("order_id") is not None and cur is not None:
                ahead_s += max(0.0, cur - snap.get("sigma", 0.0))
            for flavors, n in self.store.queued_up_to(order.id).items():
                c, _ = self.planner.cycle_time(flavors)
                ahead_s += n * c
            basis = self.planner.cycle_time(order.flavors)[1]
            out["position"] = self.store.position(order.id)
        else:
            own = (
                order.cycle_s
                if order.cycle_s is not None
                else self.planner.cycle_time(order.flavors)[0]
            )
            sigma = snap.get("sigma", 0.0) if snap.get("order_id") == order.id else 0.0
            ahead_s = max(0.0, own - sigma)
            out["position"] = 0
        wait = ahead_s / self.speed
        out.update(
            estimated_ready_s=wait, estimated_ready_at=time.time() + wait, estimate_basis=basis
        )
        return out

    def quote(self, flavors: list[str]) -> dict[str, Any]:
        """The wait for an order of these flavors placed now (nothing is stored).

        Raises:
            InputError: A bad flavor list (as for :meth:`submit`).
        """
        order, _ = parse_order_body(self.cell, {"flavors": flavors}, "GET /api/wait")
        snap = self.executor.snapshot()
        ahead = 0.0
        if snap.get("order_id") is not None and snap.get("cycle_s") is not None:
            ahead += max(0.0, snap["cycle_s"] - snap.get("sigma", 0.0))
        counts = self.store.queued_up_to(2**62)
        ahead += sum(n * self.planner.cycle_time(f)[0] for f, n in counts.items())
        own, basis = self.planner.cycle_time(order)
        plan = self.planner.cached(order)  # what the sensor costs, once the order is planned
        return {
            "flavors": list(order),
            "queue_length": sum(counts.values()),
            "estimated_ready_s": (ahead + own) / self.speed,
            "estimate_basis": basis,
            "sensing_cost_s": None if plan is None else plan.sensing_slowdown_s,
        }

    def stats(self) -> dict[str, Any]:
        """Today's numbers (since 00:00 UTC): served, orders/hour, cycle times, SSM."""
        now = time.time()
        day = now - now % 86400
        todays = [o for o in self.store.orders(limit=1_000_000) if o.created_at >= day]
        served = [o for o in todays if o.ready_at is not None]
        cycles = [o.cycle_s for o in served if o.cycle_s is not None]
        real = [
            (o.ready_at - o.started_at)
            for o in served
            if o.ready_at is not None and o.started_at is not None
        ]
        first = min((o.started_at for o in served if o.started_at), default=now)
        hours = max((now - first) / 3600.0, 1e-9)
        count = {
            s: sum(o.status == s for o in todays)
            for s in (
                "queued",
                "preparing",
                "ready",
                "collected",
                "cancelled",
                "failed",
                "interrupted",
            )
        }
        return {
            "orders": len(todays),
            "served": len(served),
            "by_status": count,
            "orders_per_hour": len(served) / hours if served else 0.0,
            "planned_cycle_s": _summary(cycles),
            "wall_to_ready_s": _summary(real),
            "ssm_delay_s": sum(o.delay_s or 0.0 for o in served),
            "ssm_stops": sum(o.ssm_stops for o in served),
            "people_frames": self.feed.frames,
            "speed": self.speed,
            "paused": self.executor.paused,
        }


def _summary(xs: list[float]) -> dict[str, float | None]:
    if not xs:
        return {"mean": None, "min": None, "max": None}
    return {"mean": sum(xs) / len(xs), "min": min(xs), "max": max(xs)}
