"""The arm in the loop: drivers that know where the arm is, and the loop that streams plans.

* :mod:`~conebot.robot.driver` — the :class:`Driver` protocol, :class:`JointState`,
  :class:`DriverFault` (every backend implements it);
* :mod:`~conebot.robot.clock` — wall, scaled and manual clocks;
* :mod:`~conebot.robot.ideal` — position = command (demos, fast tests);
* :mod:`~conebot.robot.dynamixel` — XM430/XM540 servos on a Protocol 2.0 bus (the
  ``dynamixel-sdk`` extra), with its control table and calibration in
  :mod:`~conebot.robot.dxl_table`.
"""

from conebot.robot.clock import Clock, ManualClock, WallClock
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

__all__ = ["BaseDriver", "Clock", "Driver", "DriverError", "DriverFault", "DriverLimits",
           "DynamixelDriver", "IdealDriver", "JointFault", "JointState", "ManualClock", "WallClock",
           "cell_limits"]  # fmt: skip
