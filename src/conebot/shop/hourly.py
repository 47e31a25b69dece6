"""Today's stats hour by hour (UTC), for the operator page's small chart: orders served per
hour, their mean planned cycle time and the delay the safety monitor (and pauses) added."""

from __future__ import annotations

import time
from collections.abc import Iterable
from typing import Any

from conebot.shop.orders import Order
from conebot.shop.store import Store

DAY_S = 86400.0
HOUR_S = 3600.0


def hours_of(orders: Iterable[Order], now: float) -> list[dict[str, Any]]:
    """One row per UTC hour of ``now``'s day, midnight up to the current hour: ``hour``
    (0..23), ``served`` (orders that became ready in it), ``cycle_s`` (their mean planned
    cycle [s], None if none) and ``ssm_delay_s`` (their added delay, summed [s]).

    Example:
        >>> from conebot.shop.orders import Order
        >>> o = Order(1, ("vanilla",), "", "ready", "", "", 0.0, 3700.0, 3720.0, None, 20.0,
        ...           1.5, 0)
        >>> [(h["hour"], h["served"], h["cycle_s"], h["ssm_delay_s"])
        ...  for h in hours_of([o], 7300.0)]
        [(0, 0, None, 0.0), (1, 1, 20.0, 1.5), (2, 0, None, 0.0)]
    """
    day = now - now % DAY_S
    rows: list[dict[str, Any]] = []
    for h in range(int((now - day) // HOUR_S) + 1):
        lo, hi = day + h * HOUR_S, day + (h + 1) * HOUR_S
        done = [o for o in orders if o.ready_at is not None and lo <= o.ready_at < hi]
        cyc = [o.cycle_s for o in done if o.cycle_s is not None]
        rows.append(
            {
                "hour": h,
                "served": len(done),
                "cycle_s": sum(cyc) / len(cyc) if cyc else None,
                "ssm_delay_s": float(sum(o.delay_s or 0.0 for o in done)),
            }
        )
    return rows


def hourly(store: Store, now: float | None = None) -> dict[str, Any]:
    """:func:`hours_of` over the store's orders: ``{"hours": [...]}``."""
    now = time.time() if now is None else now
    day = now - now % DAY_S
    todays = [o for o in store.orders(limit=1_000_000) if o.created_at >= day]
    return {"hours": hours_of(todays, now)}
