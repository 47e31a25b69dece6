"""The arm in the loop: drivers that know where the arm is, and the loop that streams plans.

* :mod:`~conebot.robot.driver` — the :class:`Driver` protocol, :class:`JointState`,
  :class:`DriverFault` (every backend implements it);
* :mod:`~conebot.robot.clock` — wall, paced and manual clocks;
* :mod:`~conebot.robot.ideal` — position = command (demos, fast tests);
* :mod:`~conebot.robot.mujoco` — the MuJoCo twin in the loop (needs ``conebot[sim]``);
* :mod:`~conebot.robot.dynamixel` — XM430/XM540 servos on a Protocol 2.0 bus (the
  ``dynamixel-sdk`` extra), with its control table and calibration in
  :mod:`~conebot.robot.dxl_table`;
* :mod:`~conebot.robot.loop` — the closed loop: read → faults → tracking → SSM → write;
* :mod:`~conebot.robot.factory` — a driver by name.
"""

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

__all__ = ["BaseDriver", "Clock", "Driver", "DriverError", "DriverFault", "DriverLimits",
           "DynamixelDriver", "IdealDriver", "JointFault", "JointState", "ManualClock",
           "MujocoDriver", "PacedClock", "WallClock", "cell_limits"]  # fmt: skip
