"""Making a driver by name (conebot.robot.factory): the refusals name what is allowed, and a
simulated arm with a state file is found where the last process left it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.errors import InputError
from conebot.robot import ManualClock
from conebot.robot.factory import DRIVERS, SIMULATED, make_driver
from conebot.robot.ideal import PositionFile

CELL = load_cell("compact")


@pytest.mark.parametrize(
    ("kind", "kw", "match"),
    [
        ("servo", {}, r"driver = 'servo' is invalid; allowed: ideal, mujoco, dynamixel"),
        ("dynamixel", {}, r"the dynamixel driver needs a serial port \(e\.g\. /dev/ttyUSB0\)"),
        ("ideal", {"port": "/dev/ttyUSB0"}, r"port = '/dev/ttyUSB0' is invalid; allowed: no port"),
        ("mujoco", {"port": "/dev/ttyUSB0"}, r"port .* the port is for the dynamixel driver"),
    ],
)
def test_a_bad_request_is_refused_saying_what_is_allowed(
    kind: str, kw: dict[str, str], match: str
) -> None:
    with pytest.raises(InputError, match=match):
        make_driver(kind, CELL, ManualClock(), **kw)  # type: ignore[arg-type]


def test_the_simulated_backends_are_drivers() -> None:
    assert set(SIMULATED) < set(DRIVERS)


def test_the_ideal_arm_is_found_where_the_last_process_left_it(tmp_path: Path) -> None:
    state = tmp_path / "arm.pos"
    home = np.array(CELL.station("home").q)
    a = make_driver("ideal", CELL, ManualClock(), state_path=state)
    a.connect()
    np.testing.assert_array_equal(a.read().q, home)  # a new file: home, and kept
    q = home + np.array([0.01, -0.02, 0.015, 0.0])
    a.hold()
    a.command(q, np.zeros(4))
    a.close()
    b = make_driver("ideal", CELL, ManualClock(), state_path=state)
    b.connect()
    np.testing.assert_array_equal(b.read().q, q)
    b.close()


def test_a_kept_position_outside_the_limits_is_not_believed(tmp_path: Path) -> None:
    state = tmp_path / "arm.pos"
    f = PositionFile(state)
    f.write(np.array([0.0, 10.0, 0.0, 0.0]))  # joint 2 beyond its limit
    f.close()
    d = make_driver("ideal", CELL, ManualClock(), state_path=state)
    d.connect()
    np.testing.assert_array_equal(d.read().q, CELL.station("home").q)
    d.close()
    f = PositionFile(state)
    np.testing.assert_array_equal(f.read(), CELL.station("home").q)  # rewritten
    f.close()
