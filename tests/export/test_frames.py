"""The frame arithmetic every exported model shares (conebot.export.frames), against scipy's
rotations and conebot.model.kinematics: URDF roll-pitch-yaw, z onto a direction, the
per-joint chain composed at q equal to frames(), numbers that read back exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conebot import load_cell
from conebot.export.frames import (
    body_frames,
    joint_chain,
    link_poses,
    num,
    rot_z,
    rpy,
    xml_comment,
    z_to,
)
from conebot.model.kinematics import frames

ARM = load_cell("compact").arm


def _pose(x: float, y: float, z: float, qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([qx, qy, qz, qw]).as_matrix()
    T[:3, 3] = x, y, z
    return T


def test_rpy_is_urdf_s_fixed_axis_xyz() -> None:
    rng = np.random.default_rng(0)
    for R in Rotation.random(200, random_state=rng).as_matrix():
        roll, pitch, yaw = rpy(R)
        # URDF: R = Rz(yaw)·Ry(pitch)·Rx(roll), i.e. extrinsic x, then y, then z
        np.testing.assert_allclose(
            Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix(), R, atol=1e-12
        )


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2])
def test_rpy_at_gimbal_lock_still_rebuilds_the_rotation(pitch: float) -> None:
    R = Rotation.from_euler("xyz", [0.3, pitch, -1.1]).as_matrix()
    roll, p, yaw = rpy(R)
    assert yaw == 0.0 and p == pytest.approx(pitch, abs=1e-12)
    np.testing.assert_allclose(Rotation.from_euler("xyz", [roll, p, yaw]).as_matrix(), R, atol=1e-7)


def test_z_to_is_a_rotation_taking_z_onto_the_direction() -> None:
    rng = np.random.default_rng(1)
    dirs = [*rng.normal(size=(100, 3)), np.array([1.0, 0, 0]), np.array([0, 0, -2.0])]
    for d in dirs:
        R = z_to(d)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(R[:, 2], d / np.linalg.norm(d), atol=1e-12)


def test_the_joint_chain_at_q_composes_to_the_arm_s_frames() -> None:
    """Each joint's quaternion pose times the next, and the tool's, give the TCP pose of
    conebot's own forward kinematics (a product of DH transforms)."""
    chain, tcp = joint_chain(ARM)
    rng = np.random.default_rng(2)
    for q in rng.uniform(-3.0, 3.0, (20, 4)):
        T = np.eye(4)
        for pose in link_poses(chain, q.tolist()):
            T = T @ _pose(*pose)
        np.testing.assert_allclose(T @ _pose(*tcp), frames(ARM, q)[-1], atol=1e-12)
    assert len(body_frames(ARM)[0]) == 4
    np.testing.assert_allclose(
        link_poses([(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)], [0.4])[0][3:],
        Rotation.from_matrix(rot_z(0.4)[:3, :3]).as_quat(),
        atol=1e-15,
    )


def test_numbers_read_back_to_the_same_double_and_comments_are_valid_xml() -> None:
    for x in [0.1, 1 / 3, -2.5e-17, 1e300, math.pi]:
        assert float(num(x)) == x
    assert num(0.0) == num(-0.0) == "0"
    assert xml_comment("a---b-") == "<!-- a- - -b -->"
    assert "--" not in xml_comment("x----y")[4:-3]
