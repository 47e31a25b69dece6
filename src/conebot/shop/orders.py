"""The shop's order model and the storage contract (:class:`Store`) a database implements.

Order states: ``queued`` → ``preparing`` (with its step) → ``ready`` → ``collected``, or
``cancelled``, ``failed`` (with a reason) or ``interrupted`` (the server died while it was
being prepared; a half-made cone is not resumed). :class:`conebot.shop.store.SqliteStore` is
the embedded implementation.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Protocol

from conebot.errors import ConebotError
from conebot.trajectory.plan import Plan

STATUSES = ("queued", "preparing", "ready", "collected", "cancelled", "failed", "interrupted")
"""Every order status, in lifecycle order."""
TERMINAL = frozenset({"collected", "cancelled", "failed", "interrupted"})
"""Statuses an order never leaves."""


class IdempotencyConflictError(ConebotError):
    """An ``Idempotency-Key`` already names an order with a different body."""


@dataclass(frozen=True, slots=True)
class Order:
    """One order as stored.

    Attributes:
        id: Order number (1, 2, …), also its place in the queue.
        flavors: Flavors, bottom first (lower case, from the menu).
        name: The customer's name as typed ("" if none); shown escaped, never as markup.
        status: One of :data:`STATUSES`.
        step: While preparing: "cone", "flavor 2: mango", "handing over" ("" otherwise).
        reason: Why it was cancelled, failed or interrupted ("" otherwise).
        created_at: When it was acknowledged (Unix time) [s].
        started_at: When preparing began (Unix time) [s], or None.
        ready_at: When it became ready (Unix time) [s], or None.
        finished_at: When it was collected/cancelled/failed/interrupted [s], or None.
        cycle_s: Planned cycle time (the planner's) [s], or None before planning.
        delay_s: Time the safety monitor and pauses added [s], or None.
        ssm_stops: Protective stops during its cycle.
    """

    id: int
    flavors: tuple[str, ...]
    name: str
    status: str
    step: str
    reason: str
    created_at: float
    started_at: float | None
    ready_at: float | None
    finished_at: float | None
    cycle_s: float | None
    delay_s: float | None
    ssm_stops: int

    def public(self) -> dict[str, Any]:
        """The order as the JSON API shows it."""
        return {
            "id": self.id,
            "flavors": list(self.flavors),
            "name": self.name,
            "status": self.status,
            "step": self.step,
            "reason": self.reason,
            "created_at": self.created_at,
            "started_at": self.started_at,
            "ready_at": self.ready_at,
            "finished_at": self.finished_at,
            "cycle_s": self.cycle_s,
            "delay_s": self.delay_s,
            "ssm_stops": self.ssm_stops,
        }


class Store(Protocol):
    """What the shop needs from its database (implemented by :class:`SqliteStore`)."""

    def create_order(
        self, key: str | None, body_hash: str, flavors: tuple[str, ...], name: str, now: float
    ) -> tuple[Order, bool]:
        """Store a new order (or find the one with this idempotency key): (order, created)."""

    def get(self, order_id: int) -> Order | None:
        """The order with this id, or None."""

    def orders(self, statuses: Iterable[str] = (), limit: int = 200) -> list[Order]:
        """Orders (with one of ``statuses``, or all), newest first, at most ``limit``."""

    def next_queued(self) -> Order | None:
        """The oldest queued order, or None."""

    def position(self, order_id: int) -> int:
        """How many queued orders are ahead of this one."""

    def queued_up_to(self, order_id: int) -> dict[tuple[str, ...], int]:
        """Per flavor combination, how many queued orders up to this one have it."""

    def transition(
        self, order_id: int, expect: Iterable[str], status: str, now: float, **fields: Any
    ) -> bool:
        """Move an order to ``status`` if it is in one of ``expect`` (compare and set)."""

    def log(self, kind: str, now: float, order_id: int | None = None, **detail: Any) -> int:
        """Append an event to the log; its id."""

    def events(
        self, after: int = 0, order_id: int | None = None, limit: int = 500
    ) -> list[dict[str, Any]]:
        """Events after an id (of one order, or all), oldest first, at most ``limit``."""

    def recover(self, now: float) -> list[int]:
        """After a restart: mark orders left ``preparing`` as interrupted; their ids."""

    def cycle_time(self, cell: str, flavors: tuple[str, ...]) -> float | None:
        """The planned cycle time [s] of this order on this cell, if known."""

    def cycle_times(self, cell: str) -> dict[tuple[str, ...], float]:
        """Every known cycle time [s] on this cell."""

    def put_cycle_time(self, cell: str, flavors: tuple[str, ...], cycle_s: float) -> None:
        """Remember a planned cycle time [s]."""

    def setting(self, key: str, default: str = "") -> str:
        """A stored setting (e.g. paused), or ``default``."""

    def put_setting(self, key: str, value: str, now: float) -> None:
        """Store a setting."""


def stop_labels(plan: Plan) -> list[int]:
    """For each segment, the index of the route stop it serves (1 cone, 2.. flavors, …).

    A move serves the stop it heads for (a via move the next station), a dwell the stop it
    rests at: route = home, cone, flavor 1..n, customer, home.
    """
    stop, out = 0, []
    for seg in plan.segments:
        if seg.kind == "move":
            out.append(stop + 1)
            stop += seg.target != "via"
        else:
            out.append(stop)
    return out


def step_name(order: tuple[str, ...], stop: int) -> str:
    """What the order is at while the arm serves route stop ``stop``."""
    n = len(order)
    if stop <= 1:
        return "cone"
    if stop <= n + 1:
        return f"flavor {stop - 1}: {order[stop - 2]}"
    return "handing over" if stop == n + 2 else "returning home"
