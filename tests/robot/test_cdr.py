"""The fixed-layout CDR packers write, byte for byte, what rosbags' serializer writes (an
independent implementation), for seeded random stamps and values."""

from __future__ import annotations

import numpy as np
import pytest

from conebot.errors import InputError
from conebot.robot.cdr import JointStatePacker, TransformsPacker

rosbags = pytest.importorskip("rosbags")
from rosbags.typesys import Stores, get_typestore  # noqa: E402

STORE = get_typestore(Stores.ROS2_HUMBLE)
T = STORE.types
NAMES = ("joint1", "joint2", "joint3", "joint4")


def _header(ns: int, frame: str) -> object:
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame
    )


@pytest.mark.parametrize("lengths", [(4, 4, 4), (4, 0, 0), (4, 4, 0), (4, 0, 4)])
def test_joint_states_are_what_rosbags_serializes(lengths: tuple[int, int, int]) -> None:
    rng = np.random.default_rng(24)
    p = JointStatePacker(NAMES, lengths)
    for _ in range(200):
        ns = int(rng.integers(0, 2**31 * 10**9))
        pos, vel, eff = (rng.normal(0, 3, n) for n in lengths)
        msg = T["sensor_msgs/msg/JointState"](
            header=_header(ns, ""), name=list(NAMES), position=pos, velocity=vel, effort=eff
        )
        want = bytes(STORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
        assert p.pack(ns, pos.tolist(), vel.tolist(), eff.tolist()) == want


def test_transforms_are_what_rosbags_serializes() -> None:
    rng = np.random.default_rng(7)
    frames = [("base_link", "link1"), ("link1", "link2"), ("link2", "link3"), ("link3", "l4")]
    p = TransformsPacker(frames)
    g = "geometry_msgs/msg/"
    for _ in range(200):
        ns = int(rng.integers(0, 2**31 * 10**9))
        poses = rng.normal(0, 1, (len(frames), 7))
        msg = T["tf2_msgs/msg/TFMessage"](
            transforms=[
                T[g + "TransformStamped"](
                    header=_header(ns, a),
                    child_frame_id=b,
                    transform=T[g + "Transform"](
                        translation=T[g + "Vector3"](*pose[:3]),
                        rotation=T[g + "Quaternion"](*pose[3:]),
                    ),
                )
                for (a, b), pose in zip(frames, poses, strict=True)
            ]
        )
        want = bytes(STORE.serialize_cdr(msg, "tf2_msgs/msg/TFMessage"))
        assert p.pack(ns, poses.tolist()) == want


def test_lengths_other_than_none_or_all_are_refused() -> None:
    with pytest.raises(InputError, match=r"lengths = \(4, 2, 0\) is invalid; allowed: each 0 or 4"):
        JointStatePacker(NAMES, (4, 2, 0))
