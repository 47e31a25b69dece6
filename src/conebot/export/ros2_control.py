"""The arm for ros2_control and MoveIt: the ``<ros2_control>`` block, the controllers, the limits.

* :func:`ros2_control_xml` — the URDF's ``<ros2_control>`` block: one system on
  :data:`HARDWARE_PLUGIN` (ros2_control's mock hardware, which echoes each position command
  as the position state), the four joints each with a ``position`` command interface bounded
  by the joint's limits and ``position`` and ``velocity`` state interfaces, the positions
  starting at the home station;
* :func:`ros2_controllers_yaml` — the controller manager at the cell's control rate with a
  ``joint_trajectory_controller/JointTrajectoryController`` on those interfaces (its path
  tolerance per joint is the cell's tracking tolerance, its goal tolerance the station
  tolerance: the thresholds at which conebot's own loop stops) and a joint state broadcaster;
* :func:`joint_limits_yaml` — MoveIt's ``joint_limits.yaml`` (the keys of ros2_control's
  ``joint_limits`` parameters): position, velocity, acceleration, jerk and effort per joint
  in rad, rad/s, rad/s², rad/s³ and N·m; an unbounded limit is ``has_…_limits: false`` (as
  MoveIt's Setup Assistant writes it)."""

from __future__ import annotations

import math
from typing import Any
from xml.sax.saxutils import quoteattr

from conebot._version import __version__
from conebot.dynamics.rnea import require_dynamics
from conebot.export.frames import JOINT_NAMES, num, xml_comment
from conebot.export.yaml_text import dump
from conebot.model.arm import Arm
from conebot.model.cell import Cell

HARDWARE_PLUGIN = "mock_components/GenericSystem"
"""ros2_control's mock hardware (package hardware_interface): runs the description as it is."""
COMMAND_INTERFACES = ("position",)
STATE_INTERFACES = ("position", "velocity")
TRAJECTORY_CONTROLLER = "joint_trajectory_controller"
TRAJECTORY_CONTROLLER_TYPE = "joint_trajectory_controller/JointTrajectoryController"
STATE_BROADCASTER = "joint_state_broadcaster"
STATE_BROADCASTER_TYPE = "joint_state_broadcaster/JointStateBroadcaster"


def ros2_control_xml(cell: Cell) -> list[str]:
    """The ``<ros2_control>`` block of the cell's URDF, as lines (indented for ``<robot>``).

    Example:
        >>> from conebot.config import load_cell
        >>> ros2_control_xml(load_cell("compact"))[2]
        '    <hardware><plugin>mock_components/GenericSystem</plugin></hardware>'
    """
    lim = cell.arm.limits
    home = cell.station("home").q
    out = [
        "  "
        + xml_comment(
            f"ros2_control's mock hardware (conebot {__version__}, cell "
            f"{cell.name!r}): a real arm's driver plugin replaces it"
        ),
        f'  <ros2_control name={quoteattr(cell.name + "_mock")} type="system">',
        f"    <hardware><plugin>{HARDWARE_PLUGIN}</plugin></hardware>",
    ]
    for j, name in enumerate(JOINT_NAMES):
        out.append(f'    <joint name="{name}">')
        for ci in COMMAND_INTERFACES:
            out += [
                f'      <command_interface name="{ci}">',
                f'        <param name="min">{num(lim.position_min[j])}</param>',
                f'        <param name="max">{num(lim.position_max[j])}</param>',
                "      </command_interface>",
            ]
        for si in STATE_INTERFACES:
            initial = home[j] if si == "position" else 0.0
            out += [
                f'      <state_interface name="{si}">',
                f'        <param name="initial_value">{num(initial)}</param>',
                "      </state_interface>",
            ]
        out.append("    </joint>")
    out.append("  </ros2_control>")
    return out


def ros2_controllers_yaml(cell: Cell) -> str:
    """``ros2_controllers.yaml``: the controller manager and its two controllers.

    The update rate is the cell's driver rate rounded to a whole hertz (the controller
    manager takes an integer).

    Example:
        >>> import yaml
        >>> from conebot.config import load_cell
        >>> y = yaml.safe_load(ros2_controllers_yaml(load_cell("compact")))
        >>> y["controller_manager"]["ros__parameters"]["update_rate"]
        100
    """
    drv = cell.driver
    constraints: dict[str, Any] = {}
    for j, name in enumerate(JOINT_NAMES):
        constraints[name] = {
            "trajectory": float(drv.tracking_tolerance[j]),
            "goal": float(drv.station_tolerance),
        }
    data = {
        "controller_manager": {
            "ros__parameters": {
                "update_rate": round(drv.rate_hz),
                TRAJECTORY_CONTROLLER: {"type": TRAJECTORY_CONTROLLER_TYPE},
                STATE_BROADCASTER: {"type": STATE_BROADCASTER_TYPE},
            }
        },
        TRAJECTORY_CONTROLLER: {
            "ros__parameters": {
                "joints": list(JOINT_NAMES),
                "command_interfaces": list(COMMAND_INTERFACES),
                "state_interfaces": list(STATE_INTERFACES),
                "constraints": constraints,
            }
        },
    }
    return dump(
        data,
        f"ros2_control controllers of conebot cell {cell.name!r} (conebot "
        f"{__version__}).\nUpdate rate: the cell's [driver] rate_hz [Hz]. Trajectory "
        "tolerance: its tracking_tolerance,\ngoal tolerance: its station_tolerance "
        "[rad].",
    )


def joint_limits_yaml(arm: Arm) -> str:
    """MoveIt's ``joint_limits.yaml`` of the arm (SI units: rad, rad/s, rad/s², rad/s³, N·m).

    Raises:
        InputError: The arm has no inertial model (the effort limits are its motors').

    Example:
        >>> import yaml
        >>> from conebot.config import load_cell
        >>> y = yaml.safe_load(joint_limits_yaml(load_cell("compact").arm))
        >>> y["joint_limits"]["joint1"]["has_jerk_limits"]
        True
    """
    dyn = require_dynamics(arm)
    lim = arm.limits
    joints = {}
    for j, name in enumerate(JOINT_NAMES):
        v, jerk = lim.velocity[j], lim.jerk[j]
        joints[name] = {
            "has_position_limits": True,
            "min_position": float(lim.position_min[j]),
            "max_position": float(lim.position_max[j]),
            "has_velocity_limits": math.isfinite(v),
            "max_velocity": float(v) if math.isfinite(v) else 0.0,
            "has_acceleration_limits": True,
            "max_acceleration": float(lim.acceleration[j]),
            "has_jerk_limits": math.isfinite(jerk),
            "max_jerk": float(jerk) if math.isfinite(jerk) else 0.0,
            "has_effort_limits": True,
            "max_effort": float(dyn.motors[j].torque_max),
        }
    data = {
        "default_velocity_scaling_factor": 1.0,
        "default_acceleration_scaling_factor": 1.0,
        "joint_limits": joints,
    }
    return dump(
        data,
        f"Joint limits of conebot arm {arm.name!r} (conebot {__version__}), SI "
        "units: rad, rad/s, rad/s^2, rad/s^3, N*m.\nA limit conebot leaves unbounded is "
        "has_..._limits: false. Scaling 1.0: the arm's own limits.",
    )
