"""The flight recorder, read back by two readers that share no code with it or each other:
``rosbags`` (its own MCAP container reader and CDR deserializer) and ``mcap``'s reader with
``mcap-ros2-support``'s decoder (which parses the embedded ``ros2msg`` schemas, as Foxglove
does). What the file holds must be what the loop executed: every reading and set point to the
bit, the frames equal to conebot's forward kinematics, the events the loop reported."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conebot.config import load_cell
from conebot.errors import InputError
from conebot.export.frames import body_frames
from conebot.model.kinematics import fk, frames
from conebot.planning import plan_order
from conebot.robot.clock import ManualClock
from conebot.robot.factory import make_driver
from conebot.robot.loop import ControlLoop, People
from conebot.robot.loop_recording import LoopRecording
from conebot.robot.recorder import EVENTS_TOPIC, MARKER_PERIOD_S, FlightRecorder
from conebot.robot.recording import read_recording
from tests.helpers import hand_over_station

pytest.importorskip("mcap")
pytest.importorskip("mcap_ros2")
pytest.importorskip("rosbags")
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

CELL = load_cell("compact")
STORE = get_typestore(Stores.ROS2_HUMBLE)


class Run:
    """One recorded ControlLoop run and what the loop itself saw."""

    def __init__(self, tmp: Path, driver: str) -> None:
        self.plan = plan_order(["vanilla"], CELL)
        self.path = tmp / f"{driver}.mcap"
        hand = hand_over_station(CELL, "vanilla")
        clock = ManualClock()
        arm = make_driver(driver, CELL, clock)
        arm.connect()
        self.readings: list[tuple[float, Any, np.ndarray]] = []

        def people(t: float) -> People:
            on = bool(hand.active(t))
            return People(
                hand.position(t).reshape(-1, 3)[: int(on)],
                np.full(int(on), hand.radius),
                np.zeros(int(on)),
                ("hand",) * int(on),
            )

        self.wall0 = time.time_ns()
        with FlightRecorder(self.path, CELL, info={"source": "test", "driver": driver}) as rec:
            self.hooks = hooks = LoopRecording(rec, 1 / arm.rate_hz, self.plan)

            def read(t: float, state: Any, q_ref: np.ndarray) -> None:
                self.readings.append((t, state, q_ref.copy()))
                hooks.on_read(t, state, q_ref)

            self.result = ControlLoop(
                arm,
                CELL,
                clock,
                people=people,
                on_read=read,
                on_tick=hooks.on_tick,
                on_event=hooks.on_event,
            ).run(self.plan)
        self.wall1 = time.time_ns()
        self.counts = dict(rec.counts)
        arm.close()


@pytest.fixture(scope="module", params=["ideal", "mujoco"])
def run(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Run:
    if request.param == "mujoco":
        pytest.importorskip("mujoco")
    return Run(tmp_path_factory.mktemp("rec"), request.param)


def _mcap(path: Path) -> dict[str, list[tuple[Any, Any]]]:
    """topic → [(mcap message, decoded)] with mcap's reader and mcap-ros2-support's decoder."""
    out: dict[str, list[tuple[Any, Any]]] = {}
    factory = DecoderFactory()
    with path.open("rb") as f:
        for schema, ch, msg in make_reader(f).iter_messages(log_time_order=False):
            if ch.message_encoding == "json":  # schemaless JSON: the events
                dec = json.loads(msg.data)
            else:
                decoder = factory.decoder_for(ch.message_encoding, schema)
                assert decoder is not None, ch.topic
                dec = decoder(msg.data)
            out.setdefault(ch.topic, []).append((msg, dec))
    return out


def _rosbags(path: Path) -> tuple[dict[str, str], dict[str, list[tuple[int, Any]]]]:
    """(topic → type, topic → [(log time, message)]) with rosbags' own reader."""
    msgs: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path], default_typestore=STORE) as r:
        types = {c.topic: c.msgtype for c in r.connections}
        for c, ns, raw in r.messages():
            m = raw if c.topic == EVENTS_TOPIC else r.deserialize(raw, c.msgtype)
            msgs.setdefault(c.topic, []).append((ns, m))
    return types, msgs


def test_the_run_ended_and_was_a_real_one(run: Run) -> None:
    r = run.result
    assert r.outcome == "done" and r.cycles > 1000
    assert len(r.ssm_events) > 0  # the hand made the monitor slow down: events to record
    if run.path.stem == "mujoco":
        assert r.tracking_error_max.max() > 1e-4  # the twin's servo error: not trivially zero


def test_topics_types_and_counts_are_the_loop_s(run: Run) -> None:
    types, msgs = _rosbags(run.path)
    assert types == {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/joint_commands": "sensor_msgs/msg/JointState",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/robot_description": "std_msgs/msg/String",
        "/markers": "visualization_msgs/msg/MarkerArray",
        "/conebot/events": "__schemaless__",
    }
    n = run.result.cycles
    assert len(run.result.trace_t) == n  # one checked reading per cycle (nothing failed)
    counts = {t: len(m) for t, m in msgs.items()}
    assert counts["/joint_states"] == counts["/tf"] == n
    assert counts["/joint_commands"] == n + 1  # the hold at t = 0, then one per cycle
    assert counts["/tf_static"] == counts["/robot_description"] == 1
    assert counts == run.counts == {t: len(m) for t, m in _mcap(run.path).items()}


def test_timestamps_are_real_strictly_increasing_and_the_loop_s_clock(run: Run) -> None:
    by_topic = _mcap(run.path)
    for topic, rows in by_topic.items():
        ns = np.array([m.log_time for m, _ in rows])
        if topic == "/markers":  # the fixtures and the first people may share t = 0
            assert np.all(np.diff(ns) >= 0) and np.all(np.diff(ns)[1:] > 0)
        else:
            assert np.all(np.diff(ns) > 0), topic
        assert all(m.publish_time == m.log_time for m, _ in rows)
        if topic.startswith("/joint") or topic == "/tf":
            stamps = [
                d.header.stamp if hasattr(d, "header") else d.transforms[0].header.stamp
                for _, d in rows
            ]
            assert [s.sec * 10**9 + s.nanosec for s in stamps] == ns.tolist()
    meas = np.array([m.log_time for m, _ in by_topic["/joint_states"]])
    assert run.wall0 <= meas[0] <= run.wall1  # the first reading's wall time
    t = run.result.trace_t  # then the loop's own clock (no late cycles on a manual clock)
    np.testing.assert_array_equal(meas - meas[0], np.round(t * 1e9).astype(np.int64))
    cmd = np.array([m.log_time for m, _ in by_topic["/joint_commands"]])
    period = round(1e9 / CELL.driver.rate_hz)
    assert cmd[0] == meas[0] and np.all(np.abs(cmd[1:] - meas - period) <= 1)


def test_values_are_what_was_executed(run: Run) -> None:
    _, msgs = _rosbags(run.path)
    js = [m for _, m in msgs["/joint_states"]]
    q = np.array([m.position for m in js])
    np.testing.assert_array_equal(q, run.result.trace_q)  # float64, to the bit
    states = [s for _, s, _ in run.readings]
    np.testing.assert_array_equal(np.array([m.velocity for m in js]), [s.qd for s in states])
    np.testing.assert_array_equal(np.array([m.effort for m in js]), [s.effort for s in states])
    assert all(list(m.name) == ["joint1", "joint2", "joint3", "joint4"] for m in js)
    cmd = np.array([m.position for _, m in msgs["/joint_commands"]])
    np.testing.assert_array_equal(cmd[0], run.readings[0][2])  # the hold: what cycle 0 checks
    np.testing.assert_array_equal(cmd[1:], run.result.trace_cmd)
    assert all(len(m.velocity) == len(m.effort) == 0 for _, m in msgs["/joint_commands"])


def _matrix(tr: Any) -> np.ndarray:
    T = np.eye(4)
    r = tr.transform.rotation
    T[:3, :3] = Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix()
    T[:3, 3] = [tr.transform.translation.x, tr.transform.translation.y, tr.transform.translation.z]
    return T


def test_tf_frames_are_conebot_s_fk_of_the_measured_q(run: Run) -> None:
    by_topic = _mcap(run.path)
    ((_, static),) = by_topic["/tf_static"]
    (tcp,) = static.transforms
    assert (tcp.header.frame_id, tcp.child_frame_id) == ("link4", "tcp")
    _, after = body_frames(CELL.arm)
    q = run.result.trace_q
    for k in range(0, len(q), 37):
        tf = by_topic["/tf"][k][1].transforms
        assert [(t.header.frame_id, t.child_frame_id) for t in tf] == [
            ("base_link", "link1"),
            ("link1", "link2"),
            ("link2", "link3"),
            ("link3", "link4"),
        ]
        T = np.eye(4)
        want = frames(CELL.arm, q[k])
        for i, t in enumerate(tf):
            T = T @ _matrix(t)
            np.testing.assert_allclose(T @ after[i], want[i + 1], atol=1e-12)
        np.testing.assert_allclose(T @ _matrix(tcp), fk(CELL.arm, q[k]), atol=1e-12)


def test_events_are_the_loop_s_and_the_plan_s_steps(run: Run) -> None:
    _, msgs = _rosbags(run.path)
    events = [json.loads(raw) for _, raw in msgs[EVENTS_TOPIC]]  # rosbags hands raw bytes
    kinds = [e["kind"] for e in events]
    assert kinds[0] == "start" and kinds[-1] == "end"
    ssm = [e for e in events if e["kind"] == "ssm"]
    assert [(e["event"], e["t_s"]) for e in ssm] == [(e.kind, e.t_s) for e in run.result.ssm_events]
    labels = [e["label"] for e in events if e["kind"] == "segment"]
    assert labels == [s.label for s in run.plan.segments]
    end = events[-1]
    assert end["outcome"] == run.result.outcome and end["cycles"] == run.result.cycles
    assert end["sigma"] == run.result.sigma


def test_people_and_their_protective_distance_are_markers(run: Run) -> None:
    rows = [d for _, d in _mcap(run.path)["/markers"]]
    fixtures = rows[0].markers
    boxes = CELL.geometry.boxes
    assert len(fixtures) == len(boxes) + (CELL.geometry.floor is not None)
    for m, b in zip(fixtures, boxes, strict=False):
        assert (m.ns, m.type, m.header.frame_id) == ("fixtures", 1, "base_link")
        np.testing.assert_allclose([m.scale.x, m.scale.y, m.scale.z], 2 * b.half)
        np.testing.assert_allclose(
            [m.pose.position.x, m.pose.position.y, m.pose.position.z], b.center
        )
    seen = rows[1:]
    assert seen and all(
        m.ns in ("people", "protective") and m.text == "hand" for r in seen for m in r.markers
    )
    t = np.array(
        [r.markers[0].header.stamp.sec + r.markers[0].header.stamp.nanosec / 1e9 for r in seen]
    )
    assert np.min(np.diff(t)) >= MARKER_PERIOD_S - 1e-6  # throttled
    binding = [r for r in seen if len(r.markers) == 2]
    assert binding  # the monitor was slowed by the hand: its S_p sphere is there
    for r in binding:
        person, sp = r.markers
        assert sp.scale.x > person.scale.x  # r + S_p about the same centre
        assert (sp.pose.position.x, sp.pose.position.y) == (
            person.pose.position.x,
            person.pose.position.y,
        )


def test_the_report_of_the_file_is_the_run_s(run: Run) -> None:
    rep = read_recording(run.path).report()
    r = run.result
    assert rep["tracking_error_max_rad"] == r.tracking_error_max.tolist()  # exactly
    assert rep["cycles"] == r.cycles and rep["readings"] == len(r.trace_t)
    assert rep["duration_s"] == r.t_s and rep["outcome"] == r.outcome
    assert rep["events"]["ssm"] == len(r.ssm_events)
    assert rep["driver"] == run.path.stem and rep["source"] == "test"


def test_a_run_that_raises_is_still_recorded_whole(tmp_path: Path) -> None:
    path = tmp_path / "crash.mcap"
    with pytest.raises(RuntimeError, match="boom"), FlightRecorder(path, CELL) as rec:
        rec.measured(0.0, np.zeros(4), np.zeros(4), None)
        rec.event(0.0, "end", {"outcome": "fault"})
        raise RuntimeError("boom")
    assert read_recording(path).report()["outcome"] == "fault"
    assert [p.name for p in tmp_path.iterdir()] == ["crash.mcap"]  # no temporary left


def test_a_late_host_moves_later_stamps_on(tmp_path: Path) -> None:
    path = tmp_path / "late.mcap"
    with FlightRecorder(path, CELL, start_ns=10**18) as rec:
        hooks = LoopRecording(rec, 0.01)
        hooks.on_event("late", {"t_s": 1.0, "late_s": 0.25})
        rec.measured(1.01, np.zeros(4), np.zeros(4), None)
    rows = _mcap(path)
    assert rows["/joint_states"][0][0].log_time == 10**18 + 1_260_000_000
    assert rows[EVENTS_TOPIC][0][0].log_time == 10**18 + 1_000_000_000


def test_a_failing_recorder_never_stops_the_arm(tmp_path: Path) -> None:
    clock = ManualClock()
    arm = make_driver("ideal", CELL, clock)
    arm.connect()
    plan = plan_order(["mango"], CELL)
    with FlightRecorder(tmp_path / "full.mcap", CELL) as rec:
        hooks = LoopRecording(rec, 0.01, plan)
        written = [0]

        def disk_full(*args: Any) -> None:
            written[0] += 1
            if written[0] > 50:
                raise OSError(28, "No space left on device")

        rec._write = disk_full  # type: ignore[method-assign]
        result = ControlLoop(
            arm, CELL, clock, on_read=hooks.on_read, on_tick=hooks.on_tick, on_event=hooks.on_event
        ).run(plan)
    assert result.outcome == "done"
    assert "recording stopped" in hooks.failed and "No space left on device" in hooks.failed


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b"", "not an MCAP file"),
        (b"hello, this is text", "not an MCAP file"),
    ],
)
def test_bad_files_are_refused_naming_them(tmp_path: Path, content: bytes, why: str) -> None:
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    with pytest.raises(InputError, match=f"^{path}: {why}"):
        read_recording(path)


def test_a_cut_file_and_a_foreign_one_are_refused(tmp_path: Path) -> None:
    from mcap.writer import Writer

    whole = tmp_path / "whole.mcap"
    with FlightRecorder(whole, CELL) as rec:
        for k in range(3000):
            rec.measured(k * 0.01, np.full(4, k * 1e-4), np.zeros(4), None)
            rec.commanded(k * 0.01, np.zeros(4))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    with pytest.raises(InputError, match=f"^{cut}: a damaged or cut-short MCAP file"):
        read_recording(cut)
    other = tmp_path / "other.mcap"
    with other.open("wb") as f:
        w = Writer(f)
        w.start()
        w.add_message(w.register_channel("/x", "json", 0), 1, b"{}", 1)
        w.finish()
    with pytest.raises(
        InputError,
        match=f"^{other}: no /joint_states, /joint_commands of "
        "type sensor_msgs/msg/JointState: not a conebot recording",
    ):
        read_recording(other)
    with pytest.raises(InputError, match="cannot read"):
        read_recording(tmp_path / "absent.mcap")
