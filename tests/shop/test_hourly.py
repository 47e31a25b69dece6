"""Today's stats hour by hour (conebot.shop.hourly), on orders written out here: the UTC day
of ``now``, hours half-open [lo, hi), means over orders with a cycle, delays summed."""

from __future__ import annotations

import types

from conebot.shop.hourly import hourly, hours_of
from conebot.shop.orders import Order

DAY = 20_000 * 86400.0  # a UTC midnight (2024-10-04)


def _order(
    oid: int,
    ready_at: float | None,
    cycle_s: float | None = 20.0,
    delay_s: float | None = 0.0,
    created_at: float = DAY,
) -> Order:
    return Order(
        oid,
        ("vanilla",),
        "",
        "ready",
        "",
        "",
        created_at,
        None,
        ready_at,
        None,
        cycle_s,
        delay_s,
        0,
    )


def test_orders_fall_in_the_hour_they_became_ready() -> None:
    orders = [
        _order(1, DAY + 10.0, 20.0, 1.5),
        _order(2, DAY + 3599.999, 30.0, None),
        _order(3, DAY + 3600.0, None, 2.0),  # the next hour; no cycle known
        _order(4, DAY + 2 * 3600 + 5, 18.0, 0.25),
        _order(5, None),  # not ready
        _order(6, DAY - 1.0),
    ]  # yesterday
    now = DAY + 2 * 3600 + 60.0  # 02:01 UTC
    rows = hours_of(orders, now)
    assert rows == [
        {"hour": 0, "served": 2, "cycle_s": 25.0, "ssm_delay_s": 1.5},
        {"hour": 1, "served": 1, "cycle_s": None, "ssm_delay_s": 2.0},
        {"hour": 2, "served": 1, "cycle_s": 18.0, "ssm_delay_s": 0.25},
    ]


def test_just_after_midnight_there_is_one_empty_hour() -> None:
    assert hours_of([], DAY + 1.0) == [
        {"hour": 0, "served": 0, "cycle_s": None, "ssm_delay_s": 0.0}
    ]
    assert len(hours_of([], DAY + 86399.0)) == 24


def test_the_store_s_orders_created_before_today_are_left_out() -> None:
    created_yesterday = _order(7, DAY + 30.0, 40.0, 3.0, created_at=DAY - 600.0)
    today = _order(8, DAY + 40.0, 20.0, 1.0)
    store = types.SimpleNamespace(orders=lambda limit: [created_yesterday, today])
    out = hourly(store, DAY + 100.0)  # type: ignore[arg-type]
    assert out == {"hours": [{"hour": 0, "served": 1, "cycle_s": 20.0, "ssm_delay_s": 1.0}]}
