"""Reading a flight recording back: what the arm did, as arrays, and the run's report.

:func:`read_recording` opens a file :class:`~conebot.robot.recorder.FlightRecorder` wrote with
``mcap``'s reader and decodes the ROS 2 messages with ``rosbags``; :meth:`Recording.report`
says how the run went from the file alone: duration, cycles, the largest tracking error per
joint (|measured − the set point in force|: the latest ``/joint_commands`` stamped no later
than half a control period after the reading, which is exactly what the loop checked), and
the events by kind.
"""

from __future__ import annotations

import json
import struct
from collections import Counter
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.shapes import MovingSphere
from conebot.robot.driver import DOF
from conebot.robot.recorder import CELL_ATTACHMENT, EVENTS_TOPIC, METADATA, NEEDS, TOPICS

MAGIC = b"\x89MCAP0\r\n"
NEEDED = ("/joint_states", "/joint_commands")
"""Topics without which a file is no conebot recording."""


@dataclass(frozen=True, slots=True)
class Recording:
    """One run as recorded.

    Attributes:
        path: The file.
        info: The ``conebot`` metadata (source, cell, order, driver, rate_hz, …).
        cell_toml: The cell's TOML text as attached, or None.
        start_ns: Wall time of t = 0, the first reading [ns since the epoch].
        t: Reading times since the start (n,) [s].
        q: Measured joint angles (n, 4) [rad].
        qd: Measured joint velocities (n, 4) [rad/s] (empty columns: (n, 0)).
        t_cmd: Set point times (m,) [s].
        q_cmd: Set points (m, 4) [rad].
        events: The events in time order, each ``{"kind", "t_s", …}``.
        counts: Messages per topic.
        people: The people seen (from ``/markers``), as moving spheres.
    """

    path: Path
    info: dict[str, Any]
    cell_toml: str | None
    start_ns: int
    t: FloatArray
    q: FloatArray
    qd: FloatArray
    t_cmd: FloatArray
    q_cmd: FloatArray
    events: tuple[dict[str, Any], ...]
    counts: dict[str, int]
    people: tuple[MovingSphere, ...]

    @property
    def period_s(self) -> float:
        """The control period [s] (from the metadata's ``rate_hz``)."""
        return 1.0 / float(self.info.get("rate_hz", 100.0))

    def set_points(self) -> FloatArray:
        """The set point in force at each reading (n, 4) [rad] (NaN before the first)."""
        half = 0.5 * self.period_s
        k = np.searchsorted(self.t_cmd, self.t + half, side="right") - 1
        out = np.full_like(self.q, np.nan)
        ok = k >= 0
        out[ok] = self.q_cmd[k[ok]]
        return out

    def tracking_error(self) -> FloatArray:
        """|measured − set point in force| per reading and joint (n, 4) [rad]."""
        out: FloatArray = np.abs(self.q - self.set_points())
        return out

    def end(self) -> dict[str, Any]:
        """The ``end`` event (outcome, reason, cycles, …), or {} if the run did not end."""
        return next((e for e in reversed(self.events) if e["kind"] == "end"), {})

    def report(self) -> dict[str, Any]:
        """How the run went, from the file alone (see the module docstring)."""
        err = self.tracking_error()
        worst = np.nanmax(err, axis=0) if err.size and np.isfinite(err).any() else np.zeros(4)
        end = self.end()
        return {
            "file": str(self.path),
            "source": self.info.get("source", ""),
            "cell": self.info.get("cell", ""),
            "order": self.info.get("order", []),
            "driver": self.info.get("driver", ""),
            "order_id": self.info.get("order_id"),
            "start": datetime.fromtimestamp(self.start_ns / 1e9, UTC).isoformat(),
            "rate_hz": float(self.info.get("rate_hz", 0.0)),
            "duration_s": recorded_duration(self),
            "cycles": int(end.get("cycles", self.t_cmd.size)),
            "readings": int(self.t.size),
            "outcome": end.get("outcome", "unfinished"),
            "reason": end.get("reason", ""),
            "tracking_error_max_rad": np.nan_to_num(worst).tolist(),
            "tracking_error_max_deg": np.degrees(np.nan_to_num(worst)).tolist(),
            "events": dict(Counter(e["kind"] for e in self.events)),
            "topics": self.counts,
        }


def _bad(path: Path, why: str) -> InputError:
    return InputError(f"{path}: {why}")


def read_recording(path: str | Path) -> Recording:
    """Read a flight recording.

    Raises:
        InputError: Naming the file and why: missing, not an MCAP file, cut short, or
            without the joint topics of a conebot recording.
    """
    try:
        from mcap.exceptions import McapError
        from mcap.reader import make_reader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise InputError(NEEDS) from None
    p = Path(path)
    store = get_typestore(Stores.ROS2_HUMBLE)
    info: dict[str, Any] = {}
    cell_toml = None
    rows: dict[str, list[tuple[int, Any]]] = {t: [] for t in (*TOPICS, EVENTS_TOPIC)}
    try:
        with p.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise _bad(p, "no summary: the file was cut short (mcap recover repairs it)")
            types = {
                c.topic: summary.schemas[c.schema_id].name if c.schema_id else ""
                for c in summary.channels.values()
            }
            missing = [t for t in NEEDED if types.get(t) != TOPICS[t]]
            if missing:
                raise _bad(
                    p,
                    f"no {', '.join(missing)} of type {TOPICS[NEEDED[0]]}: not a conebot recording",
                )
            for rec in reader.iter_metadata():
                if rec.name == METADATA:
                    info = {k: _value(v) for k, v in rec.metadata.items()}
            for att in reader.iter_attachments():
                if att.name == CELL_ATTACHMENT:
                    cell_toml = bytes(att.data).decode("utf-8")
            for _, ch, msg in reader.iter_messages(log_time_order=True):
                if ch.topic in rows:
                    rows[ch.topic].append((msg.log_time, msg.data))
    except OSError as exc:
        raise _bad(p, f"cannot read ({exc.strerror or exc})") from None
    except (McapError, ValueError, KeyError, UnicodeDecodeError, struct.error, EOFError) as exc:
        if isinstance(exc, InputError):
            raise
        if not _magic(p):
            raise _bad(p, "not an MCAP file (it does not start with the MCAP magic)") from None
        raise _bad(
            p,
            f"a damaged or cut-short MCAP file (mcap recover repairs a cut one; "
            f"{type(exc).__name__}: {exc})",
        ) from None
    if not rows["/joint_states"]:
        raise _bad(p, "no /joint_states messages: nothing was recorded")
    start = rows["/joint_states"][0][0]  # t = 0: the first reading (the opening is earlier)

    def joints(topic: str) -> tuple[FloatArray, FloatArray, FloatArray]:
        msgs: list[Any] = [store.deserialize_cdr(d, TOPICS[topic]) for _, d in rows[topic]]
        t = np.array([(ns - start) / 1e9 for ns, _ in rows[topic]])
        if any(len(m.position) != DOF for m in msgs):
            raise _bad(p, f"{topic}: joint states that are not of {DOF} joints")
        q = np.array([m.position for m in msgs], dtype=np.float64).reshape(-1, 4)
        qd = np.array([m.velocity for m in msgs], dtype=np.float64)
        return t, q, qd.reshape(len(msgs), -1) if msgs else np.zeros((0, 4))

    try:
        t, q, qd = joints("/joint_states")
        t_cmd, q_cmd, _ = joints("/joint_commands")
        events = tuple(json.loads(d) for _, d in rows[EVENTS_TOPIC])
        people = _people(store, rows["/markers"], start)
    except InputError:
        raise
    except Exception as exc:  # rosbags' own errors are no ConebotError: name the file
        raise _bad(p, f"undecodable messages ({type(exc).__name__}: {exc})") from None
    counts = {k: len(v) for k, v in rows.items()}
    return Recording(p, info, cell_toml, start, t, q, qd, t_cmd, q_cmd, events, counts, people)


def _magic(p: Path) -> bool:
    """Whether the file starts as an MCAP file does."""
    with p.open("rb") as f:
        return f.read(len(MAGIC)) == MAGIC


def _value(text: str) -> Any:
    """A metadata value: JSON where it parses as JSON, else the text itself."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def _people(store: Any, rows: list[tuple[int, bytes]], start: int) -> tuple[MovingSphere, ...]:
    """Each person's track from the ``people`` markers (the name in the marker's text)."""
    tracks: dict[str, list[tuple[float, FloatArray, float]]] = {}
    for ns, data in rows:
        for m in store.deserialize_cdr(data, TOPICS["/markers"]).markers:
            if m.ns == "people" and m.text:
                c = np.array([m.pose.position.x, m.pose.position.y, m.pose.position.z])
                tracks.setdefault(m.text, []).append(((ns - start) / 1e9, c, m.scale.x / 2))
    out = []
    for name, pts in tracks.items():
        times = np.array([p[0] for p in pts])
        keep = np.concatenate([[True], np.diff(times) > 0])
        out.append(
            MovingSphere(
                name, max(p[2] for p in pts), times[keep], np.array([p[1] for p in pts])[keep]
            )
        )
    return tuple(out)


def recorded_duration(rec: Recording) -> float:
    """The run's length [s]: its ``end`` event's time, else the last reading's."""
    end = rec.end()
    return float(end["t_s"]) if "t_s" in end else (float(rec.t[-1]) if rec.t.size else 0.0)
