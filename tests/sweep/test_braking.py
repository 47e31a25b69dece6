"""The sweep's re-check computes S_p with the monitor's own braking rates, bit for bit, on
the shipped cells' plans (issue 26: a second copy of β had drifted, gentler than the
monitor's; β is now written once, in conebot.planning.protective)."""

from __future__ import annotations

import numpy as np
import pytest

from conebot import load_cell, plan_order
from conebot.safety.ssm import _move_params
from conebot.sweep import scenario as sweep_scenario

ORDERS = (("vanilla", "vanilla"), ("vanilla", "chocolate", "mango"))


@pytest.mark.parametrize("name", ["compact", "counter", "default"])
def test_the_sweep_and_the_monitor_use_the_same_beta(name: str) -> None:
    cell = load_cell(name)
    for order in ORDERS:
        plan = plan_order(order, cell)
        monitor = _move_params(plan, cell, cell.ssm)[2]
        sweep = sweep_scenario.braking_rates(plan, cell, cell.ssm)  # what check_scenario calls
        assert np.array_equal(monitor, sweep), f"{name} {order}"
        assert np.isfinite(sweep).sum() == len(plan.moves)
