"""Dynamixel X-series facts as data: the control table, the models, units and calibration.

The XM430 and XM540 servos share one Protocol 2.0 control table (ROBOTIS e-manual, "Control
Table of EEPROM/RAM Area"); the models differ in model number and torque. Addresses below 64
are EEPROM (kept over power cycles, writable only with the torque off); from 64 on, RAM.

The calibration of :class:`~conebot.model.cell.DriverParams` maps a joint angle to a servo
position: ``ticks = 2048 + direction·gear·(q − zero_offset)·4096/2π`` (4096 ticks a motor turn,
2048 the middle of the range). Velocity counts 0.229 rpm a unit, current 2.69 mA a unit.

Effort is *estimated* from the motor current with one torque constant per model, the stall
torque over the stall current at 12 V from the e-manual's specifications. The real
torque–current curve is not a straight line (friction, saturation): take the estimate as
±30 %, good for telling a stalled joint from a free one, not for force control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.model.cell import DriverParams
from conebot.robot.driver import JointFault

REGISTERS: dict[str, tuple[int, int]] = {
    "model_number": (0, 2),
    "id": (7, 1),
    "operating_mode": (11, 1),
    "max_position_limit": (48, 4),
    "min_position_limit": (52, 4),
    "torque_enable": (64, 1),
    "hardware_error_status": (70, 1),
    "bus_watchdog": (98, 1),
    "goal_position": (116, 4),
    "present_current": (126, 2),
    "present_velocity": (128, 4),
    "present_position": (132, 4),
}
"""X-series control table: register name → (address, size in bytes)."""
EEPROM_END = 64
"""Addresses below this are EEPROM: writable only while the torque is off."""
FEEDBACK = (126, 10)
"""Present current (2 bytes), velocity (4) and position (4): one contiguous read per cycle."""
STATUS_BLOCK = (64, 7)
"""Torque enable (64) through hardware error status (70): read when a servo raises its alert."""

POSITION_MODE = 3
"""Operating mode 3: position control within the position limits (one turn, 0..4095)."""
TICKS_PER_REV = 4096
"""Position ticks a motor turn."""
CENTER_TICK = 2048
"""The middle of the position range: the joint is at ``zero_offset`` there."""
MAX_TICK = 4095
"""Highest position in position mode."""
VELOCITY_UNIT_RPM = 0.229
"""Present velocity counts this many rpm a unit."""
CURRENT_UNIT_A = 2.69e-3
"""Present current counts this many ampere a unit (XM430 and XM540)."""
WATCHDOG_UNIT_S = 0.02
"""Bus watchdog (98) counts 20 ms a unit, 1..127 (0 off; −1 reads back after it expired)."""
ALERT = 0x80
"""Status packet error byte: the servo's hardware error status is not 0."""
PROTOCOL_ERRORS = {
    1: "result fail",
    2: "instruction error",
    3: "CRC error",
    4: "data range error",
    5: "data length error",
    6: "data limit error",
    7: "access error",
}
"""Status packet error numbers (the low 7 bits of the error byte), Protocol 2.0."""
HARDWARE_ERRORS = {
    0: "input voltage",
    2: "overheating",
    3: "encoder",
    4: "electrical",
    5: "overload",
}
"""Hardware error status (70): bit → :data:`~conebot.robot.driver.FAULT_KINDS` entry."""


@dataclass(frozen=True, slots=True)
class Model:
    """One Dynamixel model's identity and torque.

    Attributes:
        name: The model's name ("XM540-W270").
        number: Its model number, read at address 0 and answered to a ping.
        stall_torque: Stall torque at 12 V [N·m].
        stall_current: Stall current at 12 V [A].
    """

    name: str
    number: int
    stall_torque: float
    stall_current: float

    @property
    def torque_constant(self) -> float:
        """Estimated torque per ampere of motor current [N·m/A] (see the module docstring)."""
        return self.stall_torque / self.stall_current


MODELS = {
    m.name: m
    for m in (
        Model("XM430-W210", 1030, 3.0, 2.3),
        Model("XM430-W350", 1020, 4.1, 2.3),
        Model("XM540-W150", 1130, 7.3, 4.4),
        Model("XM540-W270", 1120, 10.6, 4.4),
    )
}
"""The models a cell may name (:data:`~conebot.model.cell.DXL_MODELS`), by name."""


def model_name(number: int) -> str:
    """The name of a model number, or "an unknown model" (a servo the cell cannot name).

    Example:
        >>> model_name(1020), model_name(7)
        ('XM430-W350', 'an unknown model')
    """
    return next((m.name for m in MODELS.values() if m.number == number), "an unknown model")


def _calibration(p: DriverParams) -> tuple[FloatArray, FloatArray]:
    """Per joint: ticks per radian of joint motion (signed by the direction), zero offset."""
    scale = np.array(p.direction, dtype=np.float64) * np.array(p.gear, dtype=np.float64)
    return scale * TICKS_PER_REV / (2 * math.pi), np.array(p.zero_offset, dtype=np.float64)


def ticks_from_q(q: FloatArray, p: DriverParams) -> FloatArray:
    """Servo positions (..., 4) [ticks, unrounded] of joint angles q (..., 4) [rad].

    Example:
        >>> from conebot.model.cell import DriverParams
        >>> ticks_from_q(np.array([0.0, math.pi / 2, 0.0, -math.pi]), DriverParams())
        array([2048., 3072., 2048.,    0.])
    """
    per_rad, zero = _calibration(p)
    return CENTER_TICK + per_rad * (np.asarray(q, dtype=np.float64) - zero)


def q_from_ticks(ticks: FloatArray, p: DriverParams) -> FloatArray:
    """Joint angles (..., 4) [rad] of servo positions (..., 4) [ticks] (inverse of
    :func:`ticks_from_q`).

    Example:
        >>> from conebot.model.cell import DriverParams
        >>> q_from_ticks(np.array([2048, 3072, 2048, 0]), DriverParams()) / math.pi
        array([ 0. ,  0.5,  0. , -1. ])
    """
    per_rad, zero = _calibration(p)
    return zero + (np.asarray(ticks, dtype=np.float64) - CENTER_TICK) / per_rad


def qd_from_velocity(units: FloatArray, p: DriverParams) -> FloatArray:
    """Joint velocities (..., 4) [rad/s] of present velocities (..., 4) [0.229 rpm units]."""
    per_rad, _ = _calibration(p)
    ticks_per_s = np.asarray(units, dtype=np.float64) * VELOCITY_UNIT_RPM / 60.0 * TICKS_PER_REV
    return ticks_per_s / per_rad


def effort_from_current(units: FloatArray, p: DriverParams) -> FloatArray:
    """Estimated joint torques (4,) [N·m] of present currents (4,) [2.69 mA units]: the
    model's torque constant, times the gear, in the joint's sense (an approximation: see the
    module docstring)."""
    k = np.array([MODELS[m].torque_constant for m in p.models], dtype=np.float64)
    sign_gear = np.array(p.direction, dtype=np.float64) * np.array(p.gear, dtype=np.float64)
    return sign_gear * k * np.asarray(units, dtype=np.float64) * CURRENT_UNIT_A


def faults_from_hardware_error(joint: int, bits: int, servo_id: int) -> tuple[JointFault, ...]:
    """The faults a hardware error status byte reports, one per set bit (unknown bits as
    "electrical", the manual's catch-all for a servo that shut itself down).

    Example:
        >>> [f.kind for f in faults_from_hardware_error(2, 0b100100, 2)]
        ['overheating', 'overload']
    """
    out = []
    for bit in range(8):
        if bits >> bit & 1:
            kind = HARDWARE_ERRORS.get(bit, "electrical")
            out.append(
                JointFault(
                    joint, kind, f"id {servo_id}: hardware error status 0x{bits:02x}, bit {bit}"
                )
            )
    return tuple(out)
