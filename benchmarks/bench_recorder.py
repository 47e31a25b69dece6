"""The flight recorder's cost to the control loop: conebot's queued writer against ``mcap``'s
writer called in the loop (the baseline), and the loop with no recorder.

Usage:  python benchmarks/bench_recorder.py [--rounds 3] [--speed 2] [--order vanilla]

Loop: the compact cell's order on the ideal driver and a :class:`~conebot.robot.clock.PacedClock`
(the loop sleeps between cycles as on a real arm, ``--speed`` times faster than real time), a
person walking through the cell (people markers every 0.1 s, SSM events). Three runs a round,
interleaved (none, baseline, conebot), ``--rounds`` rounds, medians. Per cycle: the time the
control thread spent in the recorder's callbacks (wall time, a wait for the GIL included: what
the loop feels), the 99th percentile and the worst single call (a chunk compressed and written,
or the GIL held by the writer thread), and the CPU time of the whole process (all threads).
Also, per cycle's messages (one JointState measured, one commanded, one TFMessage of four
transforms): conebot's fixed-layout packing against rosbags' serializer and mcap-ros2-support's.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from conebot.config import load_cell
from conebot.model.shapes import MovingSphere
from conebot.planning import plan_order
from conebot.robot import recorder
from conebot.robot.clock import PacedClock
from conebot.robot.factory import make_driver
from conebot.robot.loop import ControlLoop, People
from conebot.robot.loop_recording import LoopRecording
from conebot.robot.mcap_writer import McapFile, Payload
from conebot.robot.recorder import FlightRecorder

CELL = load_cell("compact")
WALKER = MovingSphere(
    "walker", 0.15, np.array([0.0, 12.0]), np.array([[0.6, -0.8, 0.3], [0.6, 0.8, 0.3]])
)


class InLoop(McapFile):
    """The baseline: ``mcap``'s :class:`~mcap.writer.Writer` called on the control thread, as
    a recorder without a writer thread would (the message built, added, a full chunk
    compressed and written, all inside the cycle)."""

    def start(self) -> None:
        pass

    def add(self, channel: int, ns: int, data: Payload) -> None:
        self.mcap.add_message(channel, ns, data() if callable(data) else data, ns)


@contextmanager
def writer(kind: type[McapFile]) -> Iterator[None]:
    saved = recorder.McapFile
    recorder.McapFile = kind  # type: ignore[misc]
    try:
        yield
    finally:
        recorder.McapFile = saved  # type: ignore[misc]


def _people(t: float) -> People:
    if not bool(WALKER.active(t)):
        return People()
    return People(
        WALKER.position(t).reshape(1, 3), np.array([WALKER.radius]), np.zeros(1), (WALKER.name,)
    )


def one_run(plan: Any, record: Path | None, speed: float) -> tuple[float, int, list[float]]:
    """CPU seconds of one loop run (all threads), its cycles, the recorder's call times [s]."""
    clock = PacedClock(speed=speed)
    arm = make_driver("ideal", CELL, clock)
    arm.connect()
    calls: list[float] = []
    kw: dict[str, Any] = {}
    rec = None
    if record is not None:
        rec = FlightRecorder(record, CELL, info={"source": "bench"})
        hooks = LoopRecording(rec, 1 / arm.rate_hz, plan)

        def timed(f: Any) -> Any:
            def call(*a: Any) -> None:
                t0 = time.perf_counter()
                f(*a)
                calls.append(time.perf_counter() - t0)

            return call

        kw = {
            "on_read": timed(hooks.on_read),
            "on_tick": timed(hooks.on_tick),
            "on_event": timed(hooks.on_event),
        }
    loop = ControlLoop(arm, CELL, clock, people=_people, trace=False, **kw)
    t0 = time.process_time()
    result = loop.run(plan)
    if rec is not None:
        rec.close()
    cpu = time.process_time() - t0
    arm.close()
    return cpu, result.cycles, calls


CASES = {
    "no recorder": None,
    "baseline: mcap Writer in the loop": InLoop,
    "conebot: queued, mcap Writer on its own thread": McapFile,
}


def loop_rows(plan: Any, rounds: int, speed: float, tmp: Path) -> None:
    cpu: dict[str, list[float]] = {k: [] for k in CASES}
    spent: dict[str, list[float]] = {k: [] for k in CASES}
    p99: dict[str, list[float]] = {k: [] for k in CASES}
    worst: dict[str, list[float]] = {k: [] for k in CASES}
    size = 0
    with writer(McapFile):
        one_run(plan, tmp / "warm.mcap", 100.0)  # imports, caches
    for k in range(rounds):
        for name, kind in CASES.items():
            path = None if kind is None else tmp / f"r{k}.mcap"
            with writer(kind or McapFile):
                c, cycles, calls = one_run(plan, path, speed)
            cpu[name].append(c / cycles)
            if calls:
                spent[name].append(sum(calls) / cycles)
                p99[name].append(float(np.percentile(calls, 99)))
                worst[name].append(max(calls))
                size = path.stat().st_size if path else size
    print(
        "| case | in callbacks [µs/cycle] | p99 call [µs] | worst call [ms] "
        "| CPU, all threads [µs/cycle] |\n|---|---|---|---|---|"
    )
    for name in CASES:
        m = statistics.median
        row = (
            ("–", "–", "–")
            if not spent[name]
            else (
                f"{m(spent[name]) * 1e6:.0f}",
                f"{m(p99[name]) * 1e6:.0f}",
                f"{m(worst[name]) * 1e3:.2f}",
            )
        )
        print(f"| {name} | {' | '.join(row)} | {m(cpu[name]) * 1e6:.0f} |")
    print(f"\n{size / cycles:.0f} bytes a cycle in the file")


def serializers(n: int = 1000) -> None:
    from rosbags.typesys import Stores, get_typestore

    from conebot.export.frames import JOINT_NAMES, joint_chain, link_poses
    from conebot.robot.cdr import JointStatePacker, TransformsPacker

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    chain, _ = joint_chain(CELL.arm)
    frames = [("base_link", "link1"), ("link1", "link2"), ("link2", "link3"), ("link3", "link4")]
    js, cmd = JointStatePacker(JOINT_NAMES, (4, 4, 4)), JointStatePacker(JOINT_NAMES, (4, 0, 0))
    tf = TransformsPacker(frames)
    q = [0.1, 0.2, 0.3, 0.4]

    def ours() -> None:
        js.pack(1, q, q, q)
        cmd.pack(1, q, (), ())
        tf.pack(1, link_poses(chain, q))

    g = "geometry_msgs/msg/"

    def header(frame: str) -> Any:
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=2), frame_id=frame
        )

    def theirs() -> None:
        a = np.array(q)
        for vel in (a, np.zeros(0)):
            m = T["sensor_msgs/msg/JointState"](
                header=header(""), name=list(JOINT_NAMES), position=a, velocity=vel, effort=vel
            )
            store.serialize_cdr(m, "sensor_msgs/msg/JointState")
        poses = link_poses(chain, q)
        m = T["tf2_msgs/msg/TFMessage"](
            transforms=[
                T[g + "TransformStamped"](
                    header=header(p),
                    child_frame_id=c,
                    transform=T[g + "Transform"](
                        translation=T[g + "Vector3"](*pose[:3]),
                        rotation=T[g + "Quaternion"](*pose[3:]),
                    ),
                )
                for (p, c), pose in zip(frames, poses, strict=True)
            ]
        )
        store.serialize_cdr(m, "tf2_msgs/msg/TFMessage")

    rows = [("conebot.robot.cdr (fixed layout)", ours), ("rosbags serialize_cdr", theirs)]
    try:
        from mcap_ros2._dynamic import serialize_dynamic

        def enc(t: str) -> Any:
            return serialize_dynamic(
                t, store.generate_msgdef(t.replace("/", "/msg/"), ros_version=2)[0]
            )[t]

        ej, et = enc("sensor_msgs/JointState"), enc("tf2_msgs/TFMessage")
        h = {"stamp": {"sec": 1, "nanosec": 2}, "frame_id": ""}

        def mcap_ros2() -> None:
            ej({"header": h, "name": list(JOINT_NAMES), "position": q, "velocity": q, "effort": q})
            ej(
                {
                    "header": h,
                    "name": list(JOINT_NAMES),
                    "position": q,
                    "velocity": [],
                    "effort": [],
                }
            )
            poses = link_poses(chain, q)

            def tf_of(pose: Any) -> dict[str, Any]:
                return {
                    "translation": dict(zip("xyz", pose[:3], strict=True)),
                    "rotation": dict(zip("xyzw", pose[3:], strict=True)),
                }

            et(
                {
                    "transforms": [
                        {
                            "header": {**h, "frame_id": p},
                            "child_frame_id": c,
                            "transform": tf_of(pose),
                        }
                        for (p, c), pose in zip(frames, poses, strict=True)
                    ]
                }
            )

        rows.append(("mcap-ros2-support serializer", mcap_ros2))
    except ImportError:
        pass
    print("\n| one cycle's messages, serialized by | µs per cycle |\n|---|---|")
    for name, f in rows:
        f()
        best = min(_per_call(f, n) for _ in range(5))
        print(f"| {name} | {best * 1e6:.1f} |")


def _per_call(f: Any, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t0) / n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--speed", type=float, default=2.0, help="clock seconds per wall second")
    ap.add_argument("--order", nargs="+", default=["vanilla"])
    args = ap.parse_args()
    plan = plan_order(args.order, CELL)
    print(
        f"order {' → '.join(args.order)} on cell compact at {CELL.driver.rate_hz:g} Hz, "
        f"{plan.cycle_time_s:.1f} s at speed {args.speed:g}, {args.rounds} rounds, medians\n"
    )
    with tempfile.TemporaryDirectory() as tmp:
        loop_rows(plan, args.rounds, args.speed, Path(tmp))
    serializers()


if __name__ == "__main__":
    main()
