"""The MJCF of a whole cell loads and steps in MuJoCo and is the cell: bodies at conebot's FK,
fixtures, motors limited to the arm's torques, a home keyframe, TCP sensors."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from conebot import InputError
from conebot.config import load_cell
from conebot.dynamics import gravity_torque
from conebot.export.mjcf import mjcf, write_mjcf
from conebot.model.cell import Cell
from conebot.model.kinematics import frames

mujoco = pytest.importorskip("mujoco")


@functools.cache
def cell(name: str) -> Cell:
    return load_cell(name)


@pytest.mark.parametrize("name", ["default", "compact"])
def test_loads_and_steps_and_holds_against_gravity(name: str, tmp_path: Path) -> None:
    c = cell(name)
    path = tmp_path / "cell.xml"
    write_mjcf(path, c)
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    home = c.station("home").q
    np.testing.assert_allclose(data.qpos, home, atol=0)
    mujoco.mj_forward(model, data)
    F = frames(c.arm, home)
    np.testing.assert_allclose(data.site("tcp").xpos, F[4][:3, 3], atol=1e-12)
    np.testing.assert_allclose(data.sensor("tcp_pos").data, F[4][:3, 3], atol=1e-12)
    # conebot's holding torque, as the motors' command, keeps the arm still for 0.5 s
    data.ctrl[:] = gravity_torque(c.arm, home, c.arm.dynamics.payload.cone_mass)  # type: ignore[union-attr]
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert np.max(np.abs(data.qpos - home)) < 1e-6
    # at rest the TCP's linear acceleration sensor reads minus gravity (MuJoCo's convention)
    np.testing.assert_allclose(data.sensor("tcp_acc").data, [0, 0, 9.80665], atol=1e-3)


def test_the_model_is_the_cell() -> None:
    c = cell("compact")
    model = mujoco.MjModel.from_xml_string(mjcf(c, payload_kg=0.3))
    dyn = c.arm.dynamics
    assert dyn is not None
    np.testing.assert_allclose(model.actuator_ctrlrange[:, 1], dyn.torque_max)
    np.testing.assert_allclose(model.actuator_ctrlrange[:, 0], -dyn.torque_max)
    assert bool(np.all(model.actuator_ctrllimited))
    np.testing.assert_allclose(model.jnt_range[:, 1], c.arm.limits.position_max)
    np.testing.assert_allclose(model.dof_armature, [m.armature for m in dyn.motors])
    np.testing.assert_allclose(model.dof_damping, [m.viscous for m in dyn.motors])
    assert model.body("cone").mass[0] == pytest.approx(0.3)
    for box in c.geometry.boxes:
        g = model.geom(box.name)
        np.testing.assert_allclose(g.size, box.half)
        np.testing.assert_allclose(model.geom_pos[g.id], box.center)
    assert model.geom("link2").size[0] == c.geometry.link_radius[1]
    assert model.geom("cone").size[0] == c.geometry.cone_radius
    assert model.opt.timestep == 1e-3


def test_link_capsules_lie_where_conebots_do(rng: np.random.Generator) -> None:
    from conebot.model.shapes import link_capsules

    c = cell("compact")
    model = mujoco.MjModel.from_xml_string(mjcf(c))
    data = mujoco.MjData(model)
    for q in rng.uniform(-2, 2, (50, 4)):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        seg, cone = link_capsules(c.arm, q)
        for i in range(4):
            g = model.geom(f"link{i + 1}").id
            mid = data.geom_xpos[g]
            np.testing.assert_allclose(mid, seg[i].mean(axis=0), atol=1e-12)
        np.testing.assert_allclose(data.geom_xpos[model.geom("cone").id], cone, atol=1e-12)


def test_refuses_a_negative_payload() -> None:
    with pytest.raises(InputError, match=r"payload_kg = -1 is invalid"):
        mjcf(cell("compact"), payload_kg=-1)


def test_the_servo_model_is_a_clipped_pd_servo_on_the_motors(rng: np.random.Generator) -> None:
    """servo_model's actuator force is clip(u − kp·q − kv·q̇, ±τ_max), computed here by hand."""
    from conebot.export.mjcf import PAYLOAD_MIN_KG, servo_model

    c = cell("compact")
    kp, kv = 300.0, 20.0
    model = servo_model(c, 0.0, kp, kv)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert model.body_mass[model.body("cone").id] == PAYLOAD_MIN_KG  # massless: still settable
    data = mujoco.MjData(model)
    lim = np.array([m.torque_max for m in c.arm.dynamics.motors])  # type: ignore[union-attr]
    for _ in range(20):
        data.qpos[:], data.qvel[:] = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
        data.ctrl[:] = rng.uniform(-300, 300, 4)
        mujoco.mj_forward(model, data)
        want = np.clip(data.ctrl - kp * data.qpos - kv * data.qvel, -lim, lim)
        np.testing.assert_allclose(data.actuator_force, want, rtol=1e-12, atol=1e-12)
    with pytest.raises(InputError, match=r"payload_kg = -0\.5 is invalid"):
        servo_model(c, -0.5)
    with pytest.raises(InputError, match=r"kv = nan is invalid"):
        servo_model(c, kv=float("nan"))
