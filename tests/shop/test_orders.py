"""What an order is at along its route (conebot.shop.orders): the route stop each segment
serves and the step a customer reads for it, on timelines written out here and on a plan."""

from __future__ import annotations

import itertools
import types

import pytest

from conebot.config import load_cell
from conebot.planning import plan_order
from conebot.shop.orders import STATUSES, TERMINAL, Order, step_name, stop_labels


def _plan(*segs: tuple[str, str]) -> types.SimpleNamespace:
    return types.SimpleNamespace(
        segments=[types.SimpleNamespace(kind=k, target=t) for k, t in segs]
    )


def test_a_move_serves_the_stop_it_heads_for_and_a_dwell_the_stop_it_rests_at() -> None:
    # route: 0 home, 1 cone, 2 vanilla, 3 mango, 4 customer, 5 home
    plan = _plan(
        ("move", "cone"),
        ("dwell", "cone"),
        ("move", "via"),
        ("move", "vanilla"),
        ("dwell", "vanilla"),
        ("move", "mango"),
        ("move", "customer"),
        ("dwell", "customer"),
        ("move", "via"),
        ("move", "home"),
    )
    assert stop_labels(plan) == [1, 1, 2, 2, 2, 3, 4, 4, 5, 5]  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("stop", "step"),
    [
        (0, "cone"),
        (1, "cone"),
        (2, "flavor 1: vanilla"),
        (3, "flavor 2: mango"),
        (4, "handing over"),
        (5, "returning home"),
        (9, "returning home"),
    ],
)
def test_the_step_a_customer_reads_at_each_stop(stop: int, step: str) -> None:
    assert step_name(("vanilla", "mango"), stop) == step


def test_on_a_real_plan_the_labels_climb_one_stop_at_a_time() -> None:
    order = ("chocolate", "vanilla", "mango")
    plan = plan_order(list(order), load_cell("compact"))
    labels = stop_labels(plan)
    assert labels[0] == 1 and labels[-1] == len(order) + 3
    assert all(b - a in (0, 1) for a, b in itertools.pairwise(labels))
    steps = [step_name(order, s) for s in labels]
    assert list(dict.fromkeys(steps)) == [
        "cone",
        "flavor 1: chocolate",
        "flavor 2: vanilla",
        "flavor 3: mango",
        "handing over",
        "returning home",
    ]


def test_the_public_form_is_every_field_and_the_statuses_end_where_they_should() -> None:
    o = Order(3, ("mango",), "Ada", "ready", "", "", 10.0, 11.0, 30.0, None, 19.0, 0.5, 1)
    out = o.public()
    assert out == {
        "id": 3,
        "flavors": ["mango"],
        "name": "Ada",
        "status": "ready",
        "step": "",
        "reason": "",
        "created_at": 10.0,
        "started_at": 11.0,
        "ready_at": 30.0,
        "finished_at": None,
        "cycle_s": 19.0,
        "delay_s": 0.5,
        "ssm_stops": 1,
    }
    assert TERMINAL < set(STATUSES) and not TERMINAL & {"queued", "preparing", "ready"}
