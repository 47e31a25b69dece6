"""The URDF: Debian's check_urdf accepts it; pinocchio, yourdfpy and MuJoCo load it with
conebot's FK to 1e-12 on 1,000 random configurations; the tree is what it claims."""

from __future__ import annotations

import functools
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from conebot import InputError
from conebot.config import load_cell
from conebot.export import urdf, write_urdf
from conebot.export.frames import JOINT_NAMES, body_frames
from conebot.model.arm import Arm
from conebot.model.cell import Cell
from conebot.model.kinematics import frames
from tests.oracles import random_dynamics_arm

N_CONFIGS = 1000
FK_TOL = 1e-12


@functools.cache
def cell(name: str) -> Cell:
    return load_cell(name)


def _arm(which: str) -> Arm:
    return random_dynamics_arm(np.random.default_rng(3)) if which == "random" else cell(which).arm


def _text(which: str) -> str:
    c = cell("compact")
    return urdf(_arm(which), link_radius=c.geometry.link_radius, payload_kg=0.2)


def _configs(arm: Arm) -> np.ndarray:
    lo, hi = np.array(arm.limits.position_min), np.array(arm.limits.position_max)
    out: np.ndarray = np.random.default_rng(4).uniform(lo, hi, (N_CONFIGS, 4))
    return out


@pytest.mark.parametrize("which", ["compact", "default", "random"])
def test_check_urdf_accepts_it(which: str, tmp_path: Path) -> None:
    if shutil.which("check_urdf") is None:
        pytest.skip("check_urdf (Debian's liburdfdom-tools) is not installed")
    p = tmp_path / "arm.urdf"
    write_urdf(p, _arm(which), payload_kg=0.1)
    run = subprocess.run(["check_urdf", str(p)], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert "Successfully Parsed XML" in run.stdout and "root Link: base_link" in run.stdout


def test_every_joint_names_links_that_exist() -> None:
    """yourdfpy.validate() passes a joint whose parent is missing; check the tree directly."""
    root = ET.fromstring(_text("compact"))
    links = {e.get("name") for e in root.findall("link")}
    children = []
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        assert parent is not None and child is not None
        assert parent.get("link") in links and child.get("link") in links
        children.append(child.get("link"))
    assert len(children) == len(set(children)) == len(links) - 1  # a tree with one root
    assert [j.get("name") for j in root.findall("joint")][:4] == list(JOINT_NAMES)
    limit = root.find("joint/limit")
    assert limit is not None and float(limit.get("effort", "nan")) == 12.0


def _dh_from_bodies(arm: Arm, body_poses: list[np.ndarray]) -> np.ndarray:
    _, after = body_frames(arm)
    return np.array([T @ A for T, A in zip(body_poses, after, strict=True)])


@pytest.mark.parametrize("which", ["compact", "random"])
def test_pinocchio_fk_equals_conebots(which: str) -> None:
    pin = pytest.importorskip("pinocchio")
    arm = _arm(which)
    model = pin.buildModelFromXML(_text(which))
    data = model.createData()
    assert [model.names[i] for i in range(1, 5)] == list(JOINT_NAMES)
    tcp = model.getFrameId("tcp")
    Q = _configs(arm)
    F = frames(arm, Q)
    worst = 0.0
    for q, Fq in zip(Q, F, strict=True):
        pin.framesForwardKinematics(model, data, q)
        worst = max(worst, float(np.max(np.abs(data.oMf[tcp].homogeneous - Fq[4]))))
        bodies = [data.oMi[i].homogeneous for i in range(1, 5)]
        worst = max(worst, float(np.max(np.abs(_dh_from_bodies(arm, bodies) - Fq[1:]))))
    assert worst <= FK_TOL


@pytest.mark.parametrize("which", ["compact", "random"])
def test_yourdfpy_fk_equals_conebots(which: str) -> None:
    yourdfpy = pytest.importorskip("yourdfpy")
    import io

    arm = _arm(which)
    robot = yourdfpy.URDF.load(
        io.BytesIO(_text(which).encode()), build_scene_graph=True, load_meshes=False
    )
    assert robot.validate()
    assert list(robot.actuated_joint_names) == list(JOINT_NAMES)
    Q = _configs(arm)[:N_CONFIGS]
    F = frames(arm, Q)
    worst = 0.0
    for q, Fq in zip(Q, F, strict=True):
        robot.update_cfg(q)
        worst = max(worst, float(np.max(np.abs(robot.get_transform("tcp") - Fq[4]))))
    assert worst <= FK_TOL


@pytest.mark.parametrize("which", ["compact", "random"])
def test_mujoco_loads_the_urdf_with_conebots_fk(which: str) -> None:
    mujoco = pytest.importorskip("mujoco")
    arm = _arm(which)
    model = mujoco.MjModel.from_xml_string(_text(which))
    data = mujoco.MjData(model)
    ids = [model.body(f"link{i}").id for i in range(1, 5)]
    Q = _configs(arm)
    F = frames(arm, Q)
    worst = 0.0
    for q, Fq in zip(Q, F, strict=True):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        bodies = []
        for b in ids:
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = data.xmat[b].reshape(3, 3), data.xpos[b]
            bodies.append(T)
        worst = max(worst, float(np.max(np.abs(_dh_from_bodies(arm, bodies) - Fq[1:]))))
    assert worst <= FK_TOL
    # the inertials arrived: MuJoCo's link masses are the model's
    dyn = arm.dynamics
    assert dyn is not None
    np.testing.assert_allclose(model.body_mass[ids[:3]], [lk.mass for lk in dyn.links[:3]])


def test_refuses_an_arm_without_dynamics_and_bad_arguments() -> None:
    with pytest.raises(InputError, match="has no inertial model"):
        urdf(Arm(1, 1, 1, 1, 0.5))
    with pytest.raises(InputError, match=r"payload_kg = -1\.0 is invalid"):
        urdf(cell("compact").arm, payload_kg=-1.0)
    with pytest.raises(InputError, match=r"link_radius = \(1, 2\) is invalid"):
        urdf(cell("compact").arm, link_radius=(1, 2))
