"""The route an order takes and what the arm does at each stop."""

from __future__ import annotations

from conebot.planning import route
from conebot.planning.stops import station_label


def test_route_and_labels() -> None:
    assert route(("mango", "vanilla")) == ("home", "cone", "mango", "vanilla", "customer", "home")
    assert station_label("vanilla", 2) == "dispensing vanilla (flavor 2)"
    assert station_label("cone", None) == "picking up a cone"
