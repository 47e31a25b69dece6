"""Dynamixel units and calibration (conebot.robot.dxl_table), from the e-manual's numbers
written out here: 4096 ticks a motor turn around tick 2048, 0.229 rpm and 2.69 mA a unit,
the XM430-W350's 4.1 N·m at 2.3 A; the hardware error status bits by name."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from conebot.model.cell import DriverParams
from conebot.robot.dxl_table import (
    MODELS,
    effort_from_current,
    faults_from_hardware_error,
    model_name,
    q_from_ticks,
    qd_from_velocity,
    ticks_from_q,
)

GEARED = dataclasses.replace(
    DriverParams(),
    ids=(1, 2, 3, 4),
    models=("XM430-W350",) * 4,
    gear=(2.0, 1.0, 1.0, 3.0),
    direction=(1, -1, 1, -1),
    zero_offset=(0.1, 0.0, -0.2, 0.0),
)


def test_a_joint_angle_is_its_motor_turns_in_ticks_around_the_middle() -> None:
    q = np.array([0.1 + math.pi / 4, math.pi / 2, -0.2, -math.pi / 6])
    # motor turns = direction · gear · (q − zero) / 2π, then 4096 ticks a turn from 2048
    turns = np.array([2 * (math.pi / 4), -(math.pi / 2), 0.0, -3 * (-math.pi / 6)]) / (2 * math.pi)
    np.testing.assert_allclose(ticks_from_q(q, GEARED), 2048 + 4096 * turns, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ticks_from_q(q, GEARED), [3072, 1024, 2048, 3072], atol=1e-9)


def test_ticks_and_angles_round_trip_over_batches() -> None:
    rng = np.random.default_rng(3)
    q = rng.uniform(-1.0, 1.0, (7, 3, 4))
    np.testing.assert_allclose(q_from_ticks(ticks_from_q(q, GEARED), GEARED), q, atol=1e-13)
    ticks = rng.integers(0, 4096, (50, 4)).astype(float)
    np.testing.assert_allclose(ticks_from_q(q_from_ticks(ticks, GEARED), GEARED), ticks, atol=1e-9)


def test_a_velocity_unit_is_0_229_rpm_of_the_motor() -> None:
    units = np.array([100.0, 100.0, -50.0, 30.0])
    motor_rad_s = units * 0.229 * 2 * math.pi / 60
    joint = motor_rad_s / (np.array([1, -1, 1, -1]) * np.array([2.0, 1.0, 1.0, 3.0]))
    np.testing.assert_allclose(qd_from_velocity(units, GEARED), joint, rtol=1e-12)


def test_effort_is_the_current_times_the_stall_torque_constant_and_the_gear() -> None:
    units = np.array([100.0, -200.0, 0.0, 10.0])
    k = 4.1 / 2.3  # XM430-W350 at 12 V [N·m/A]
    expected = np.array([1, -1, 1, -1]) * np.array([2.0, 1.0, 1.0, 3.0]) * k * units * 2.69e-3
    np.testing.assert_allclose(effort_from_current(units, GEARED), expected, rtol=1e-12)
    assert MODELS["XM540-W270"].torque_constant == 10.6 / 4.4


def test_model_numbers_name_the_models_and_others_are_unknown() -> None:
    assert [model_name(n) for n in (1030, 1020, 1130, 1120)] == [
        "XM430-W210",
        "XM430-W350",
        "XM540-W150",
        "XM540-W270",
    ]
    assert model_name(0) == "an unknown model"


def test_each_set_error_bit_is_one_fault_named_by_the_manual() -> None:
    assert faults_from_hardware_error(3, 0, 7) == ()
    faults = faults_from_hardware_error(3, 0b0011_1101, 7)  # bits 0, 2, 3, 4, 5
    assert [f.kind for f in faults] == [
        "input voltage",
        "overheating",
        "encoder",
        "electrical",
        "overload",
    ]
    assert all(f.joint == 3 and "id 7" in f.detail and "0x3d" in f.detail for f in faults)
    assert [f.kind for f in faults_from_hardware_error(1, 0b0100_0010, 1)] == ["electrical"] * 2
