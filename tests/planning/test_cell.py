"""The cell as data: orders against the menu, station positions."""

from __future__ import annotations

import pytest

from conebot import OrderError
from conebot.config import default_cell
from conebot.planning.cell import parse_order


def test_orders() -> None:
    c = default_cell()
    assert parse_order(c, ["Vanilla", "vanilla", "MANGO"]) == ("vanilla", "vanilla", "mango")
    with pytest.raises(
        OrderError, match=r"unknown flavor 'pistachio'; menu: vanilla, chocolate, mango"
    ):
        parse_order(c, ["pistachio"])
    with pytest.raises(OrderError, match="1 to 3 flavors, got 0"):
        parse_order(c, [])
    with pytest.raises(OrderError, match="1 to 3 flavors, got 4"):
        parse_order(c, ["mango"] * 4)
