"""A plan as a ROS 2 ``trajectory_msgs/JointTrajectory``: YAML, JSON, or a rosbag2 bag.

What ros2_controllers' joint_trajectory_controller accepts: ``joint_names`` as in the URDF
(``joint1`` … ``joint4``), and points with strictly increasing ``time_from_start`` (``sec``,
``nanosec``), each with one position, velocity and acceleration per joint. The points are the
plan sampled every ``dt`` plus every law breakpoint and segment boundary (where the
acceleration steps), at whole nanoseconds; each is the plan's state at exactly that time.

The bag (rosbag2, sqlite3, through rosbags: no ROS install needed) holds the message once on
:data:`TOPIC`, logged at the bag's start time (the export's wall time unless given; its
``header.stamp`` stays 0, which joint_trajectory_controller reads as "start on arrival"), and
the plan as the arm would report it on :data:`STATES_TOPIC`: a ``sensor_msgs/JointState``
(position and velocity) at every point, stamped start + ``time_from_start``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from conebot._files import atomic_path
from conebot.errors import InputError
from conebot.export.frames import JOINT_NAMES
from conebot.export.yaml_text import yaml_float
from conebot.trajectory.plan import Plan

DEFAULT_DT_S = 0.01
"""Spacing of the sampled points [s] (a controller interpolates between them)."""
MIN_DT_S = 1e-3
TOPIC = "/joint_trajectory_controller/joint_trajectory"
"""The topic joint_trajectory_controller listens on."""
MSGTYPE = "trajectory_msgs/msg/JointTrajectory"
STATES_TOPIC = "/joint_states"
"""The topic of the plan's ``sensor_msgs/JointState`` messages in a bag."""
STATES_MSGTYPE = "sensor_msgs/msg/JointState"
NS = 1_000_000_000


def trajectory_times(plan: Plan, dt: float = DEFAULT_DT_S) -> np.ndarray:
    """The points' times [ns] (int64), strictly increasing: samples every dt and breakpoints.

    Raises:
        InputError: A dt below 1 ms or not finite.
    """
    if not (math.isfinite(dt) and dt >= MIN_DT_S):
        raise InputError.invalid("dt", dt, f"finite and ≥ {MIN_DT_S:g} [s]", "argument")
    t = np.concatenate(
        [np.arange(0.0, plan.cycle_time_s, dt), plan.breakpoints, [plan.cycle_time_s]]
    )
    ns = np.unique(np.round(t[(t >= 0) & (t <= plan.cycle_time_s)] * 1e9).astype(np.int64))
    return ns


def joint_trajectory(plan: Plan, dt: float = DEFAULT_DT_S) -> dict[str, Any]:
    """The plan as a JointTrajectory message in plain data (the YAML/JSON layout of ROS 2).

    Example:
        >>> from conebot.config import default_cell
        >>> from conebot.planning import plan_order
        >>> msg = joint_trajectory(plan_order(["mango"], default_cell()))
        >>> msg["joint_names"], msg["points"][0]["time_from_start"]
        (['joint1', 'joint2', 'joint3', 'joint4'], {'sec': 0, 'nanosec': 0})
    """
    ns = trajectory_times(plan, dt)
    q, qd, qdd, _ = plan.evaluate(ns / 1e9)
    points = [
        {
            "positions": q[k].tolist(),
            "velocities": qd[k].tolist(),
            "accelerations": qdd[k].tolist(),
            "effort": [],
            "time_from_start": {"sec": int(n // 1_000_000_000), "nanosec": int(n % 1_000_000_000)},
        }
        for k, n in enumerate(ns.tolist())
    ]
    return {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
        "joint_names": list(JOINT_NAMES),
        "points": points,
    }


def to_yaml(msg: dict[str, Any]) -> str:
    """The message as YAML (``ros2 topic pub`` / launch-file style)."""
    out = ["header:", "  stamp: {sec: 0, nanosec: 0}", "  frame_id: ''", "joint_names:"]
    out += [f"  - {n}" for n in msg["joint_names"]]
    out.append("points:")
    for p in msg["points"]:
        t = p["time_from_start"]
        out += [
            f"  - positions: [{', '.join(yaml_float(v) for v in p['positions'])}]",
            f"    velocities: [{', '.join(yaml_float(v) for v in p['velocities'])}]",
            f"    accelerations: [{', '.join(yaml_float(v) for v in p['accelerations'])}]",
            "    effort: []",
            f"    time_from_start: {{sec: {t['sec']}, nanosec: {t['nanosec']}}}",
        ]
    return "\n".join(out) + "\n"


def write_trajectory(path: str | Path, plan: Plan, dt: float = DEFAULT_DT_S) -> None:
    """Write the plan's JointTrajectory to ``path``: JSON for ``.json``, else YAML."""
    msg = joint_trajectory(plan, dt)
    text = json.dumps(msg, allow_nan=False) if str(path).endswith(".json") else to_yaml(msg)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_bag(
    path: str | Path, plan: Plan, dt: float = DEFAULT_DT_S, *, start_ns: int | None = None
) -> None:
    """Write the plan's JointTrajectory and its joint states into a new rosbag2 folder
    ``path`` (needs rosbags); ``start_ns`` is the bag's start [ns since the epoch], default
    now.

    Raises:
        InputError: When ``path`` exists, its folder cannot be written, or rosbags is missing.
    """
    try:
        from rosbags.rosbag2 import Writer
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise InputError("writing a bag needs rosbags: pip install 'conebot[bag]'") from None
    given = Path(path)
    target = Path(os.path.realpath(given))  # a dangling link: the bag is made at its target
    if target.exists():
        raise InputError(f"{given}: exists; a bag is a new folder")
    store = get_typestore(Stores.ROS2_HUMBLE)
    msg = joint_trajectory(plan, dt)
    T = store.types
    Time, Duration = T["builtin_interfaces/msg/Time"], T["builtin_interfaces/msg/Duration"]
    Point = T["trajectory_msgs/msg/JointTrajectoryPoint"]
    points = [
        Point(
            positions=np.array(p["positions"]),
            velocities=np.array(p["velocities"]),
            accelerations=np.array(p["accelerations"]),
            effort=np.zeros(0),
            time_from_start=Duration(
                sec=p["time_from_start"]["sec"], nanosec=p["time_from_start"]["nanosec"]
            ),
        )
        for p in msg["points"]
    ]
    header = T["std_msgs/msg/Header"](stamp=Time(sec=0, nanosec=0), frame_id="")
    jt = T[MSGTYPE](header=header, joint_names=list(JOINT_NAMES), points=points)
    start = time.time_ns() if start_ns is None else int(start_ns)
    ns = start + trajectory_times(plan, dt)
    states = [
        T[STATES_MSGTYPE](
            header=T["std_msgs/msg/Header"](
                stamp=Time(sec=int(n // NS), nanosec=int(n % NS)), frame_id=""
            ),
            name=list(JOINT_NAMES),
            position=np.array(p["positions"]),
            velocity=np.array(p["velocities"]),
            effort=np.zeros(0),
        )
        for n, p in zip(ns.tolist(), msg["points"], strict=True)
    ]
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    except OSError as exc:
        raise InputError(f"{given}: cannot write ({exc.strerror or exc})") from None
    try:
        with Writer(tmp / "bag", version=8) as writer:
            conn = writer.add_connection(TOPIC, MSGTYPE, typestore=store)
            writer.write(conn, start, store.serialize_cdr(jt, MSGTYPE))
            conn = writer.add_connection(STATES_TOPIC, STATES_MSGTYPE, typestore=store)
            for n, m in zip(ns.tolist(), states, strict=True):
                writer.write(conn, n, store.serialize_cdr(m, STATES_MSGTYPE))
        os.rename(tmp / "bag", target)
    except OSError as exc:  # made meanwhile, or the disk filled
        raise InputError(f"{given}: cannot write ({exc.strerror or exc})") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
