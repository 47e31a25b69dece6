"""Plans and cycle times for the shop: the library's planner, cached, and wait estimates.

An order's estimated ready time is built from the planner's real cycle times: each plan made
(by the executor, or by a background thread as soon as an unknown order arrives) stores its
cycle time in the database, per cell, so a restart keeps them. Until an order's own cycle
time is known, the estimate uses the longest known cycle with as many flavors (basis
``similar``), else the cell's cycle limit (``cycle limit``, an upper bound: the planner
refuses longer cycles). Estimates leave out what cannot be known in advance: safety stops
and pauses.
"""

from __future__ import annotations

import hashlib
import queue
import threading
from typing import Literal

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConebotError
from conebot.model.cell import Cell
from conebot.planning.planner import plan_order
from conebot.robot.driver import DriverError
from conebot.shop.store import Store
from conebot.trajectory import Law
from conebot.trajectory.plan import Plan

Basis = Literal["planned", "similar", "cycle limit"]


def cell_key(cell: Cell, law: Law | None) -> str:
    """A key that changes whenever the cell or the law changes: ``name:hash``."""
    digest = hashlib.sha256(f"{cell!r}|{law!r}".encode()).hexdigest()[:16]
    return f"{cell.name}:{digest}"


class Planner:
    """The library's planner behind a cache, with cycle times persisted in the store.

    Args:
        cell: The cell.
        store: Where cycle times are kept.
        law: The time law (None: the planner's default).
    """

    def __init__(self, cell: Cell, store: Store, law: Law | None = None) -> None:
        self.cell, self.store, self.law = cell, store, law
        self.key = cell_key(cell, law)
        self._plans: dict[tuple[str, ...], Plan] = {}
        self._lock = threading.Lock()
        self._known = store.cycle_times(self.key)
        self._todo: queue.Queue[tuple[str, ...] | None] = queue.Queue()
        self._thread: threading.Thread | None = None
        self._failed: set[tuple[str, ...]] = set()
        self._busy: dict[tuple[str, ...], threading.Lock] = {}

    def plan(self, flavors: tuple[str, ...]) -> Plan:
        """The verified plan of this order (planned once, then cached).

        Raises:
            ConebotError: The library's reason when it cannot be planned (over the cycle
                limit, infeasible).
        """
        with self._lock:
            hit = self._plans.get(flavors)
            busy = self._busy.setdefault(flavors, threading.Lock())
        if hit is not None:
            return hit
        with busy:  # one thread plans an order; another asking for it waits for that plan
            with self._lock:
                hit = self._plans.get(flavors)
            if hit is not None:
                return hit
            p = plan_order(flavors, self.cell, law=self.law)
        with self._lock:
            self._plans[flavors] = p
            new = flavors not in self._known
            self._known[flavors] = p.cycle_time_s
        if new:
            self.store.put_cycle_time(self.key, flavors, p.cycle_time_s)
        return p

    def cached(self, flavors: tuple[str, ...]) -> Plan | None:
        """The plan of this order if it was planned already, else None (never plans)."""
        with self._lock:
            return self._plans.get(flavors)

    def plan_from(self, flavors: tuple[str, ...], q: FloatArray) -> Plan:
        """The verified plan of this order starting where the arm is: ``q`` (4,) [rad] within
        the cell's ``station_tolerance`` of the cached plan's home, or of another of the home
        station's configurations (planned for it, not cached).

        Raises:
            DriverError: The arm is at no home configuration (a recovery comes first).
            ConebotError: As :meth:`plan`.
        """
        plan = self.plan(flavors)
        tol = self.cell.driver.station_tolerance
        if float(np.max(np.abs(plan.arrivals[0][1] - q))) <= tol:
            return plan
        for home in self.cell.station("home").options:  # another IK branch of home
            if float(np.max(np.abs(home - q))) <= tol:
                return plan_order(flavors, self.cell, law=self.law, home_q=home)
        raise DriverError(f"the arm is not at home (q = {np.round(q, 4).tolist()} rad)")

    def cycle_time(self, flavors: tuple[str, ...]) -> tuple[float, Basis]:
        """The cycle time to expect for this order [s] and where the number comes from.

        An unknown order is queued for the background planner (see :meth:`start`).
        """
        with self._lock:
            known = dict(self._known)
        if flavors in known:
            return known[flavors], "planned"
        if flavors not in self._failed:
            self._todo.put(flavors)
        same = [c for f, c in known.items() if len(f) == len(flavors)]
        if same:
            return max(same), "similar"
        return self.cell.max_cycle_s, "cycle limit"

    def start(self) -> None:
        """Plan unknown orders in a background thread, so estimates become exact."""
        self._thread = threading.Thread(target=self._run, name="conebot-planner", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the background planner."""
        self._todo.put(None)

    def _run(self) -> None:
        while (flavors := self._todo.get()) is not None:
            with self._lock:
                if flavors in self._known:
                    continue
            try:
                self.plan(flavors)
            except ConebotError:  # the executor reports it when the order's turn comes
                self._failed.add(flavors)
