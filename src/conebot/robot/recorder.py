"""The flight recorder: every run as an MCAP file that Foxglove, PlotJuggler and rosbags open.

One file per run: ROS 2 messages in CDR with their ``ros2msg`` schemas (``/joint_states``,
``/joint_commands``, ``/tf``, ``/tf_static``, ``/robot_description``, ``/markers``) and the
events on ``/conebot/events`` as schemaless JSON (:data:`EVENT_SCHEMA`). Every stamp is real
time [ns since the epoch]: the first reading's wall time plus the loop's time. The file is
written to a temporary sibling (:func:`~conebot._files.atomic_path`) and renamed into place by
:meth:`FlightRecorder.close`, which the context manager calls whatever ended the run. The
control thread only packs a cycle's messages (:mod:`conebot.robot.cdr`) and queues them;
``mcap``'s writer runs on a thread of its own (:mod:`conebot.robot.mcap_writer`). Needs the
``record`` extra, imported only when a recorder is made.

What each topic holds and when, the time rule, a killed run's file, the cost:
``docs/recording.md``.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Mapping, Sequence
from contextlib import ExitStack
from itertools import pairwise
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from conebot._files import atomic_path
from conebot._validate import FloatArray
from conebot._version import __version__
from conebot.config import cell_text
from conebot.errors import InputError
from conebot.export.frames import JOINT_NAMES, LINK_NAMES, joint_chain, link_poses
from conebot.model.cell import Cell
from conebot.robot.cdr import JointStatePacker, TransformsPacker
from conebot.robot.mcap_writer import McapFile, Payload, make_bytes

TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/joint_commands": "sensor_msgs/msg/JointState",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/robot_description": "std_msgs/msg/String",
    "/markers": "visualization_msgs/msg/MarkerArray",
}
"""The ROS 2 topics of a recording and their types."""
EVENTS_TOPIC = "/conebot/events"
EVENT_SCHEMA = {
    "title": "conebot.Event",
    "type": "object",
    "required": ["kind", "t_s"],
    "properties": {"kind": {"type": "string"}, "t_s": {"type": "number"}},
    "additionalProperties": True,
}
"""Every event is ``{"kind": …, "t_s": time since the start [s], …its fields}`` (this JSON
schema; the channel is schemaless JSON, see the module docstring)."""
BASE_FRAME = "base_link"
TCP_FRAME = "tcp"
MARKER_PERIOD_S = 0.1
"""People markers at most this often [s] (a vision system sends ~30 frames a second)..."""
MARKER_LIFETIME_S = 2 * MARKER_PERIOD_S
"""...each living this long, so that a person who left disappears by themselves [s]."""
METADATA = "conebot"
"""Name of the MCAP metadata record describing the run (source, cell, order, driver, …)."""
CELL_ATTACHMENT = "cell.toml"
Vec = Sequence[float] | FloatArray
NEEDS = "recording needs the record extra: pip install 'conebot[record]'"


def plain(x: Any) -> Any:
    """A value as JSON can hold it: numbers finite (NaN and inf become None), arrays lists."""
    if isinstance(x, Mapping):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple | np.ndarray):
        return [plain(v) for v in (x.tolist() if isinstance(x, np.ndarray) else x)]
    if isinstance(x, bool | int | str) or x is None:
        return x
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return str(x)


class FlightRecorder:
    """One run's MCAP file (see the module docstring); a context manager.

    Args:
        path: The ``.mcap`` file to write (its folder must exist).
        cell: The cell (arm, fixtures; its TOML text is attached as ``cell.toml``).
        start_ns: Wall time of t = 0 [ns since the epoch]; default: taken at the first
            message as ``time.time_ns()`` minus its time.
        info: What the run was (``source``, ``order``, ``driver``, ``order_id``, …), kept in
            the ``conebot`` metadata record with the cell's name and the control rate.

    Raises:
        InputError: The folder cannot be written, or the record extra is missing.

    Example:
        >>> import tempfile, pathlib
        >>> from conebot.config import load_cell
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "run.mcap"
        >>> with FlightRecorder(path, load_cell("compact"), start_ns=0) as rec:
        ...     rec.measured(0.0, [0.0] * 4, [0.0] * 4, [0.0] * 4)
        >>> path.read_bytes()[:8]
        b'\\x89MCAP0\\r\\n'
    """

    def __init__(
        self,
        path: str | Path,
        cell: Cell,
        *,
        start_ns: int | None = None,
        info: Mapping[str, Any] | None = None,
    ) -> None:
        try:
            import mcap.writer  # noqa: F401
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise InputError(NEEDS) from None
        self.path, self.cell = Path(path), cell
        self._stack = ExitStack()
        tmp = self._stack.enter_context(atomic_path(self.path))
        self._file = open(tmp, "wb")  # closed by the stack, before the rename
        self._stack.callback(self._file.close)
        self._store = get_typestore(Stores.ROS2_HUMBLE)
        self._out = McapFile(self._file, f"conebot {__version__}")
        self._mcap = self._out.mcap
        self._channels: dict[str, int] = {}
        schemas: dict[str, int] = {}
        for topic, msgtype in TOPICS.items():
            if msgtype not in schemas:
                text, _ = self._store.generate_msgdef(msgtype, ros_version=2)
                schemas[msgtype] = self._mcap.register_schema(msgtype, "ros2msg", text.encode())
            self._channels[topic] = self._mcap.register_channel(topic, "cdr", schemas[msgtype])
        self._channels[EVENTS_TOPIC] = self._mcap.register_channel(EVENTS_TOPIC, "json", 0)
        self.info = {
            "cell": cell.name,
            "rate_hz": cell.driver.rate_hz,
            "conebot": __version__,
            **(info or {}),
        }
        self._mcap.add_metadata(
            METADATA,
            {
                k: json.dumps(plain(v)) if not isinstance(v, str) else v
                for k, v in self.info.items()
            },
        )
        toml = cell_text(cell)
        if toml is not None:
            self._mcap.add_attachment(
                time.time_ns(), time.time_ns(), CELL_ATTACHMENT, "application/toml", toml.encode()
            )
        self._packers: dict[tuple[int, int, int], JointStatePacker] = {}
        self._chain, self._tcp = joint_chain(cell.arm)
        frames = [(BASE_FRAME, LINK_NAMES[0]), *pairwise(LINK_NAMES)]
        self._tf = TransformsPacker(frames)
        self._t0 = start_ns
        self._late_ns = 0
        self._last: dict[str, int] = {}
        self._people_at = -math.inf
        self._people_seen: tuple[str, ...] = ()
        self.counts: dict[str, int] = dict.fromkeys((*TOPICS, EVENTS_TOPIC), 0)
        """Messages written per topic."""
        self.closed = False
        self._begin(time.time_ns() if start_ns is None else start_ns)
        self._out.start()

    # --- time ---------------------------------------------------------------------------------
    def stamp_ns(self, t_s: float) -> int:
        """The wall time [ns] of run time ``t_s`` [s] (fixes the start on the first call)."""
        if self._t0 is None:
            self._t0 = time.time_ns() - round(t_s * 1e9)
        return self._t0 + self._late_ns + round(t_s * 1e9)

    def late(self, late_s: float) -> None:
        """The host was late by ``late_s`` [s]: later stamps move on by as much."""
        self._late_ns += round(late_s * 1e9)

    def _write(self, topic: str, ns: int, data: Payload) -> None:
        self._out.add(self._channels[topic], ns, data)
        self.counts[topic] += 1

    def _begin(self, ns: int) -> None:
        """What a viewer needs from the start, made at the opening (not in the first cycle)."""
        self._write(
            "/tf_static", ns, TransformsPacker([(LINK_NAMES[-1], TCP_FRAME)]).pack(ns, [self._tcp])
        )
        if self.cell.arm.dynamics is not None:
            from conebot.export.urdf import urdf

            text = urdf(self.cell.arm, link_radius=self.cell.geometry.link_radius)
            msg = self._store.types["std_msgs/msg/String"](data=text)
            self._write("/robot_description", ns, self._cdr(msg, "std_msgs/msg/String"))
        from conebot.robot.markers import fixture_markers

        self._write(
            "/markers",
            ns,
            self._cdr(fixture_markers(self._store, self.cell, ns), TOPICS["/markers"]),
        )

    def _packer(self, *lengths: int) -> JointStatePacker:
        key = (lengths[0], lengths[1], lengths[2])
        if key not in self._packers:
            self._packers[key] = JointStatePacker(JOINT_NAMES, key)
        return self._packers[key]

    def _cdr(self, msg: Any, msgtype: str) -> bytes:
        return bytes(self._store.serialize_cdr(msg, msgtype))

    # --- what a run writes ----------------------------------------------------------------------
    def measured(self, t_s: float, q: Vec, qd: Vec | None, effort: Vec | None) -> None:
        """A reading at run time ``t_s`` [s]: ``/joint_states`` and the links on ``/tf``.

        Args:
            t_s: Time since the run started [s].
            q: Measured joint angles (4,) [rad].
            qd: Measured joint velocities (4,) [rad/s], or None where unknown (left empty).
            effort: Joint torques (4,) [N·m], or None where unknown (left empty).
        """
        ns = self.stamp_ns(t_s)
        ql = [float(v) for v in q]
        qdl = [] if qd is None else [float(v) for v in qd]
        el = [] if effort is None else [float(v) for v in effort]
        self._write(
            "/joint_states", ns, self._packer(len(ql), len(qdl), len(el)).pack(ns, ql, qdl, el)
        )
        self._write("/tf", ns, self._tf.pack(ns, link_poses(self._chain, ql)))

    def commanded(self, t_s: float, q: Vec) -> None:
        """A set point for run time ``t_s`` [s] (where the arm is to be then) on
        ``/joint_commands``: positions (4,) [rad] only."""
        ns = self.stamp_ns(t_s)
        self._write(
            "/joint_commands", ns, self._packer(4, 0, 0).pack(ns, [float(v) for v in q], (), ())
        )

    def people(
        self,
        t_s: float,
        centers: FloatArray,
        radii: FloatArray,
        names: Sequence[str],
        binding: str = "",
        protective_m: float = math.nan,
    ) -> None:
        """The people seen at ``t_s`` [s] on ``/markers`` (at most every
        :data:`MARKER_PERIOD_S`, or when who is there changes): a sphere each, and one of
        radius r + S_p about the person who binds the monitor (``protective_m``, if finite).

        Args:
            t_s: Time since the run started [s].
            centers: (K, 3) [m] in the base frame.
            radii: (K,) [m].
            names: (K,) names.
            binding: The name of the person the monitor slows down for ("" for nobody).
            protective_m: Their protective separation distance S_p [m].
        """
        who = tuple(names)
        if not who or (t_s - self._people_at < MARKER_PERIOD_S - 1e-9 and who == self._people_seen):
            self._people_seen = who
            return
        self._people_at, self._people_seen = t_s, who
        from conebot.robot.markers import people_markers

        ns = self.stamp_ns(t_s)
        msg = make_bytes(
            lambda *a: self._cdr(people_markers(*a), TOPICS["/markers"]),
            self._store,
            ns,
            np.array(centers),
            np.array(radii),
            who,
            binding,
            protective_m,
            MARKER_LIFETIME_S,
        )  # built on the writer's thread
        self._write("/markers", ns, msg)

    def event(self, t_s: float, kind: str, fields: Mapping[str, Any] | None = None) -> None:
        """An event on ``/conebot/events`` at ``t_s`` [s] (stamps kept strictly increasing)."""
        ns = max(self.stamp_ns(t_s), self._last.get(EVENTS_TOPIC, -1) + 1)
        self._last[EVENTS_TOPIC] = ns
        body = {"kind": kind, "t_s": t_s, **plain(dict(fields or {}))}
        body["kind"], body["t_s"] = kind, float(t_s)
        self._write(EVENTS_TOPIC, ns, json.dumps(body, allow_nan=False).encode())

    # --- the end ----------------------------------------------------------------------------------
    def close(self) -> Path:
        """Finish the file (summary, index) and rename it into place; idempotent.

        Returns:
            The file.
        """
        if not self.closed:
            self.closed = True
            try:
                self._out.finish()
            except BaseException as exc:  # no half file: the temporary goes
                self._stack.__exit__(type(exc), exc, exc.__traceback__)
                raise InputError(f"{self.path}: cannot write ({exc})") from None
            self._stack.close()
        return self.path

    def __enter__(self) -> FlightRecorder:
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
