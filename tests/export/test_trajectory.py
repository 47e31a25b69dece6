"""The plan as a ROS 2 JointTrajectory (YAML, JSON) and a bag: read back, it is the plan."""

from __future__ import annotations

import functools
import json
import time
from pathlib import Path

import numpy as np
import pytest

from conebot import InputError
from conebot.config import load_cell
from conebot.export.trajectory import (
    STATES_TOPIC,
    TOPIC,
    joint_trajectory,
    trajectory_times,
    write_bag,
    write_trajectory,
)
from conebot.planning import plan_order
from conebot.trajectory.plan import Plan

yaml = pytest.importorskip("yaml")


@functools.cache
def plan() -> Plan:
    return plan_order(["vanilla", "chocolate", "mango"], load_cell("compact"))


def _check_points(msg: dict, p: Plan) -> None:  # type: ignore[type-arg]
    assert msg["joint_names"] == ["joint1", "joint2", "joint3", "joint4"]
    t = np.array(
        [
            pt["time_from_start"]["sec"] + pt["time_from_start"]["nanosec"] * 1e-9
            for pt in msg["points"]
        ]
    )
    assert t[0] == 0 and np.all(np.diff(t) > 0)
    assert t[-1] == pytest.approx(p.cycle_time_s, abs=1e-9)
    for key in ("positions", "velocities", "accelerations"):
        assert all(len(pt[key]) == 4 for pt in msg["points"])
    q, qd, qdd, _ = p.evaluate(t)
    np.testing.assert_allclose([pt["positions"] for pt in msg["points"]], q, atol=1e-12)
    np.testing.assert_allclose([pt["velocities"] for pt in msg["points"]], qd, atol=1e-12)
    np.testing.assert_allclose([pt["accelerations"] for pt in msg["points"]], qdd, atol=1e-9)
    # every law breakpoint is a point: the controller sees each acceleration step
    bp = np.round(p.breakpoints * 1e9) * 1e-9
    assert np.all(np.min(np.abs(t[:, None] - bp[None, :]), axis=0) < 1e-12)


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_file_round_trip_is_the_sampled_plan(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"plan{suffix}"
    write_trajectory(path, plan())
    text = path.read_text()
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    msg = json.loads(text) if suffix == ".json" else yaml.load(text, Loader=loader)
    _check_points(msg, plan())
    if suffix == ".yaml":
        assert msg == json.loads(json.dumps(joint_trajectory(plan())))


def test_bag_reads_back(tmp_path: Path) -> None:
    pytest.importorskip("rosbags")
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    path = tmp_path / "plan_bag"
    before = time.time_ns()
    write_bag(path, plan())
    after = time.time_ns()
    store = get_typestore(Stores.ROS2_HUMBLE)
    with Reader(path) as reader:
        conns = [c for c in reader.connections if c.topic == TOPIC]
        assert len(conns) == 1 and conns[0].msgtype == "trajectory_msgs/msg/JointTrajectory"
        rows = [
            (ns, store.deserialize_cdr(raw, c.msgtype))
            for c, ns, raw in reader.messages(connections=conns)
        ]
    assert len(rows) == 1
    stamp, m = rows[0]
    assert before <= stamp <= after  # logged at the export's wall time, not 1970
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (0, 0)  # JTC: start on arrival
    back = {
        "joint_names": list(m.joint_names),
        "points": [
            {
                "positions": list(pt.positions),
                "velocities": list(pt.velocities),
                "accelerations": list(pt.accelerations),
                "time_from_start": {
                    "sec": pt.time_from_start.sec,
                    "nanosec": pt.time_from_start.nanosec,
                },
            }
            for pt in m.points
        ],
    }
    _check_points(back, plan())
    with pytest.raises(InputError, match="exists; a bag is a new folder"):
        write_bag(path, plan())


def test_bag_has_the_plan_s_joint_states_at_real_times(tmp_path: Path) -> None:
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path = tmp_path / "plan_bag"
    start = 1_700_000_000_123_456_789
    write_bag(path, plan(), 0.02, start_ns=start)
    ns = trajectory_times(plan(), 0.02)
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        conns = [c for c in r.connections if c.topic == STATES_TOPIC]
        assert [c.msgtype for c in conns] == ["sensor_msgs/msg/JointState"]
        rows = [(t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages(conns)]
        (jt,) = [t for c, t, _ in r.messages([c for c in r.connections if c.topic == TOPIC])]
    assert jt == start
    logged = np.array([t for t, _ in rows])
    np.testing.assert_array_equal(logged, start + ns)  # strictly increasing, at the points
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in rows] == logged.tolist()
    q, qd, _, _ = plan().evaluate(ns / 1e9)
    np.testing.assert_array_equal(np.array([m.position for _, m in rows]), q)
    np.testing.assert_array_equal(np.array([m.velocity for _, m in rows]), qd)
    assert all(list(m.name) == ["joint1", "joint2", "joint3", "joint4"] for _, m in rows)


def test_a_bag_through_a_link_is_made_at_its_target(tmp_path: Path) -> None:
    """A dangling link's target is created (as for files); a link to something is refused."""
    pytest.importorskip("rosbags")
    (tmp_path / "link").symlink_to("made_bag")
    write_bag(tmp_path / "link", plan())
    assert (tmp_path / "link").is_symlink() and (tmp_path / "made_bag" / "metadata.yaml").is_file()
    with pytest.raises(InputError, match="link: exists; a bag is a new folder"):
        write_bag(tmp_path / "link", plan())


def test_refuses_a_tiny_step() -> None:
    with pytest.raises(InputError, match=r"dt = 1e-06 is invalid"):
        joint_trajectory(plan(), 1e-6)
