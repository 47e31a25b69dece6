"""The cell as data: orders against the menu, station positions."""

from __future__ import annotations

import pytest

from conebot import OrderError
from conebot.config import default_cell
from conebot.model.cell import parse_order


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


def test_stations_at_by_joints_and_by_tcp_position() -> None:
    import numpy as np

    from conebot.config import load_cell
    from conebot.model.cell import stations_at
    from conebot.model.kinematics import tcp_position

    cell = load_cell("compact")  # stations given as TCP positions, IK branches as options
    names = list(cell.stations)
    q = np.array([cell.station(n).options[-1] for n in names])
    assert stations_at(cell, q, 1e-9) == [(n,) for n in names]
    # off every joint option but on the TCP position: another IK branch reaching it
    st = cell.station(names[1])
    assert st.position is not None
    off = q[1] + np.array([0.0, 0.0, 0.0, 2e-9])  # link 4 turns: the TCP moves ~a4·2e-9 m
    tcp_err = float(np.linalg.norm(tcp_position(cell.arm, off) - st.position))
    assert (names[1] in stations_at(cell, off[None], 1e-9)[0]) == (tcp_err <= 1e-9)
    assert stations_at(cell, q[:1] + 1e-3, 1e-9) == [()]
    assert stations_at(cell, np.zeros((0, 4)), 1e-9) == []


def test_station_tcp_is_the_target_or_fk() -> None:
    import numpy as np

    from conebot.config import load_cell
    from conebot.model.kinematics import fk

    cell, compact = default_cell(), load_cell("compact")
    cone = fk(cell.arm, cell.station("cone").q)[:3, 3]
    np.testing.assert_allclose(cell.station_tcp("cone"), cone, atol=1e-15)
    np.testing.assert_array_equal(compact.station_tcp("cone"), compact.station("cone").position)
