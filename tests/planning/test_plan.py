"""The plan types: the route, dwell labels, sampling, station positions."""

from __future__ import annotations

import numpy as np
import pytest

from conebot import InputError, fk
from conebot.planning import Cell, plan_order, route
from conebot.planning.plan import station_label


def test_route_and_labels() -> None:
    assert route(("mango", "vanilla")) == ("home", "cone", "mango", "vanilla", "customer", "home")
    assert station_label("vanilla", 2) == "dispensing vanilla (flavor 2)"
    assert station_label("cone", None) == "picking up a cone"


def test_sample_ends_at_the_cycle_end_and_matches_evaluate(cell: Cell) -> None:
    plan = plan_order(["mango"], cell)
    t, q, _, _ = plan.sample(0.07)
    assert t[0] == 0 and t[-1] == plan.cycle_time_s and np.all(np.diff(t) > 0)
    q2 = plan.evaluate(t)[0]
    np.testing.assert_array_equal(q, q2)
    with pytest.raises(InputError, match="dt must be finite"):
        plan.sample(0.0)


def test_station_tcp_is_the_target_or_fk(cell: Cell, compact: Cell) -> None:
    cone = fk(cell.arm, cell.station("cone").q)[:3, 3]
    np.testing.assert_allclose(cell.station_tcp("cone"), cone, atol=1e-15)
    np.testing.assert_array_equal(compact.station_tcp("cone"), compact.station("cone").position)
