"""The shipped ``counter`` cell: its fixtures block straight legs, and the planner goes around.

Plans are re-checked independently with coal, densely (every 1 ms), against the cell's
clearance: two orders by default (30 s each on a 2-core machine), every planned order with
``CONEBOT_COUNTER_ORDERS=all``, which also plans all 39 orders (by default every fifth).
"""

from __future__ import annotations

import itertools
import os

import numpy as np
import pytest

from conebot import load_cell, plan_order
from conebot.model.cell import Cell
from conebot.planning.detours import clear
from conebot.planning.legs import Leg, straight_leg
from conebot.planning.planner import all_orders
from tests.planning.test_random_cells import _coal_min_clearance

STEP = 1 if os.environ.get("CONEBOT_COUNTER_ORDERS") == "all" else 5


@pytest.fixture(scope="module")
def counter() -> Cell:
    return load_cell("counter")


def _blocked_straight_legs(cell: Cell, plan: object) -> int:
    """How many of the plan's legs would touch a fixture (within the clearance) if moved
    straight between the same two station configurations."""
    arrivals = [q for _, q in plan.arrivals]  # type: ignore[attr-defined]
    n = 0
    for qa, qb in itertools.pairwise(arrivals):
        lg = straight_leg(cell, qa, qb, plan.law)  # type: ignore[attr-defined]
        if isinstance(lg, Leg) and not clear(cell, lg.moves):
            n += 1
    return n


def test_the_counter_needs_detours_and_gets_them(counter: Cell) -> None:
    """On the mango order two legs (cone → mango, customer → home) cannot be straight moves:
    the plan goes around both, keeps the clearance by coal, and says so per leg."""
    plan = plan_order(["mango"], counter)
    assert _blocked_straight_legs(counter, plan) >= 2
    detoured = {s.label for s in plan.moves if s.target == "via"}
    assert {"to mango", "to home"} <= detoured
    rep = plan.verification
    assert rep is not None and rep.ok and rep.contacts == ()
    assert _coal_min_clearance(plan, counter) >= counter.clearance_m - 1e-9


@pytest.mark.parametrize("order", all_orders(load_cell("counter"))[::STEP], ids=" ".join)
def test_every_counter_order_is_served_collision_free(
    counter: Cell, order: tuple[str, ...]
) -> None:
    plan = plan_order(order, counter)
    assert plan.cycle_time_s <= counter.max_cycle_s
    rep = plan.verification
    assert rep is not None and rep.ok and rep.contacts == ()
    assert rep.min_clearance_m >= counter.clearance_m - 1e-12
    if STEP == 1 or order == ("vanilla", "chocolate", "vanilla"):
        coal_min = _coal_min_clearance(plan, counter)
        assert coal_min >= counter.clearance_m - 1e-9
        # the report's minimum comes from the verifier's samples (its motion bound is what
        # proves the clearance): it agrees with coal's dense one to well under a millimetre
        assert abs(coal_min - rep.min_clearance_m) < 1e-4
    assert np.isfinite(plan.cycle_time_s)
