"""The arm in the loop: drivers that know where the arm is, and the loop that streams plans.

* :mod:`~conebot.robot.driver` — the :class:`Driver` protocol, :class:`JointState`,
  :class:`DriverFault` (every backend implements it);
* :mod:`~conebot.robot.clock` — wall, paced and manual clocks; :mod:`~conebot.robot.ideal` —
  position = command (demos, fast tests); :mod:`~conebot.robot.factory` — a driver by name;
* :mod:`~conebot.robot.mujoco` — the MuJoCo twin in the loop (needs ``conebot[sim]``);
* :mod:`~conebot.robot.dynamixel` — XM430/XM540 servos on a Protocol 2.0 bus (the
  ``dynamixel-sdk`` extra; control table and calibration in :mod:`~conebot.robot.dxl_table`,
  the bus's transactions in :mod:`~conebot.robot.dxl_bus`);
* :mod:`~conebot.robot.loop` — the closed loop: read → faults → tracking → SSM → write.

Names are imported on first use (``__getattr__``, PEP 562): the command line's ``DriverError``
does not import MuJoCo's driver and the export room (≈60 ms of start-up, issue 25).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover - the names as type checkers see them
    from conebot.robot.clock import Clock, ManualClock, PacedClock, WallClock
    from conebot.robot.driver import (
        BaseDriver,
        Driver,
        DriverError,
        DriverFault,
        DriverLimits,
        JointFault,
        JointState,
    )
    from conebot.robot.dynamixel import DynamixelDriver
    from conebot.robot.ideal import IdealDriver, cell_limits
    from conebot.robot.mujoco import MujocoDriver

_HOME = {
    "Clock": "clock",
    "ManualClock": "clock",
    "PacedClock": "clock",
    "WallClock": "clock",
    "BaseDriver": "driver",
    "Driver": "driver",
    "DriverError": "driver",
    "DriverFault": "driver",
    "DriverLimits": "driver",
    "JointFault": "driver",
    "JointState": "driver",
    "DynamixelDriver": "dynamixel",
    "IdealDriver": "ideal",
    "cell_limits": "ideal",
    "MujocoDriver": "mujoco",
}
"""The module each public name lives in."""

__all__ = [
    "BaseDriver",
    "Clock",
    "Driver",
    "DriverError",
    "DriverFault",
    "DriverLimits",
    "DynamixelDriver",
    "IdealDriver",
    "JointFault",
    "JointState",
    "ManualClock",
    "MujocoDriver",
    "PacedClock",
    "WallClock",
    "cell_limits",
]


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use (PEP 562)."""
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'conebot.robot' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"conebot.robot.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOME})
