"""The customer-facing board (conebot.shop.board): the shop's status in three words and the
order numbers by status, oldest first — from a store and an executor stood in here."""

from __future__ import annotations

import types

import pytest

from conebot.shop.arm import STATES
from conebot.shop.board import STOPPED_STATES, board, shop_status


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("paused", [False, True])
def test_a_customer_sees_stopped_paused_or_open(state: str, paused: bool) -> None:
    expected = (
        "stopped"
        if state in ("stopping", "stopped", "estop", "fault")
        else "paused"
        if paused
        else "open"
    )
    assert shop_status(state, paused) == expected


def test_every_stopped_state_is_an_executor_state() -> None:
    assert set(STOPPED_STATES) <= set(STATES)


def test_the_board_lists_numbers_by_status_oldest_first() -> None:
    orders = [
        types.SimpleNamespace(id=i, status=s)
        for i, s in [
            (9, "ready"),
            (4, "preparing"),
            (12, "queued"),
            (3, "ready"),
            (13, "queued"),
            (7, "queued"),
        ]
    ]
    asked: list[tuple[str, ...]] = []

    def listed(statuses: tuple[str, ...], limit: int) -> list[types.SimpleNamespace]:
        asked.append(statuses)
        return orders

    shop = types.SimpleNamespace(
        store=types.SimpleNamespace(orders=listed),
        executor=types.SimpleNamespace(state="running", paused=True),
    )
    out = board(shop)  # type: ignore[arg-type]
    assert out == {"shop": "paused", "ready": [3, 9], "preparing": [4], "queued": 3}
    assert asked == [("queued", "preparing", "ready")]  # nothing finished, failed or cancelled
