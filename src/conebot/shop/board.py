"""What customer pages may know about the shop as a whole: open, paused or stopped, and the
pickup board (order numbers being made and ready to collect) — numbers only, no names."""

from __future__ import annotations

from typing import Any

from conebot.shop.service import Shop

STOPPED_STATES = ("stopping", "stopped", "estop", "fault")
"""Executor states a customer is told as "stopped" (the staff must act before it goes on)."""


def shop_status(state: str, paused: bool) -> str:
    """The shop as a customer sees it: ``stopped``, ``paused`` or ``open``.

    Args:
        state: The executor's state (:data:`conebot.shop.arm.STATES`).
        paused: Whether the queue is held.

    Example:
        >>> shop_status("estop", True), shop_status("idle", True), shop_status("running", False)
        ('stopped', 'paused', 'open')
    """
    if state in STOPPED_STATES:
        return "stopped"
    return "paused" if paused else "open"


def board(shop: Shop) -> dict[str, Any]:
    """The public board: ``shop`` (:func:`shop_status`), the ``ready`` and ``preparing``
    order numbers (oldest first) and how many orders are ``queued``."""
    ex = shop.executor
    active = shop.store.orders(("queued", "preparing", "ready"), limit=200)
    ids = {s: sorted(o.id for o in active if o.status == s) for s in ("preparing", "ready")}
    return {
        "shop": shop_status(ex.state, ex.paused),
        "ready": ids["ready"],
        "preparing": ids["preparing"],
        "queued": sum(o.status == "queued" for o in active),
    }
