"""The arm in the loop: drivers that know where the arm is, and the loop that streams plans.

* :mod:`~conebot.robot.driver` — the :class:`Driver` protocol, :class:`JointState`,
  :class:`DriverFault` (every backend implements it);
* :mod:`~conebot.robot.clock` — wall, scaled and manual clocks;
* :mod:`~conebot.robot.ideal` — position = command (demos, fast tests);
* :mod:`~conebot.robot.mujoco` — the MuJoCo twin in the loop (needs ``conebot[sim]``).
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
from conebot.robot.ideal import IdealDriver, cell_limits
from conebot.robot.mujoco import MujocoDriver

__all__ = ["BaseDriver", "Clock", "Driver", "DriverError", "DriverFault", "DriverLimits",
           "IdealDriver", "JointFault", "JointState", "ManualClock", "MujocoDriver",
           "WallClock", "cell_limits"]  # fmt: skip
