"""``conebot replay FILE.mcap`` (a flight recording's report and pictures), and ``--record``:
the option ``run`` and ``simulate`` record with."""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from conebot.cli.args import (
    EXIT_OK,
    UsageError,
    add_json,
    add_pictures,
    cell_from,
    flag,
)
from conebot.cli.output import emit
from conebot.model.cell import Cell


def add_record(p: argparse.ArgumentParser) -> None:
    """``--record FILE.mcap``."""
    p.add_argument(
        "--record",
        metavar="FILE.mcap",
        help="record the run: joint states, set points, TF, markers and events in "
        "an MCAP file (Foxglove, PlotJuggler, rosbags; see conebot replay)",
    )


def check_record(args: argparse.Namespace) -> None:
    """Refuse a ``--record`` that names no ``.mcap`` file (before any work is done)."""
    if args.record is not None and not args.record.lower().endswith(".mcap"):
        raise UsageError(f"--record must name an .mcap file, got {args.record!r}")


def open_recorder(args: argparse.Namespace, cell: Cell, **info: Any) -> Any:
    """The :class:`~conebot.robot.recorder.FlightRecorder` ``--record`` asks for, or None."""
    check_record(args)
    if args.record is None:
        return None
    from conebot.robot.recorder import FlightRecorder

    with flag("--record"):
        return FlightRecorder(args.record, cell, info=info)


class _Segment:
    """A recorded step on the run's own clock, as the pictures read a plan's segment."""

    def __init__(
        self,
        kind: str,
        start_s: float,
        duration_s: float,
        origin: str,
        target: str,
        label: str,
        move: Any,
    ) -> None:
        self.kind, self.start_s, self.duration_s = kind, start_s, duration_s
        self.origin, self.target, self.label, self.move = origin, target, label, move


class _Span:
    """The recorded motion over one segment, as the pictures read a plan's move."""

    def __init__(self, run: _Recorded, start_s: float) -> None:
        self.run, self.start_s = run, start_s

    def evaluate(self, t: Any) -> tuple[Any, Any, Any, Any]:
        return self.run.evaluate(np.asarray(t) + self.start_s)


class _Recorded:
    """A recording as a plan's timeline (for :mod:`conebot.viz`): the measured joints, and
    the segments at the times the run reached them."""

    def __init__(self, rec: Any) -> None:
        self.rec = rec
        self.order = tuple(rec.info.get("order", ()))
        self.law, self.cell_name = "recorded", rec.info.get("cell", "")
        self.cycle_time_s = float(rec.t[-1])
        steps = [e for e in rec.events if e["kind"] == "segment"] or [
            {"t_s": 0.0, "segment_kind": "move", "origin": "", "target": "", "label": "run"}
        ]
        ends = [float(e["t_s"]) for e in steps[1:]] + [self.cycle_time_s]
        self.segments = [
            _Segment(
                e.get("segment_kind", "move"),
                float(e["t_s"]),
                max(0.0, end - e["t_s"]),
                e.get("origin", ""),
                e.get("target", ""),
                e.get("label", ""),
                _Span(self, float(e["t_s"])),
            )
            for e, end in zip(steps, ends, strict=True)
        ]
        self.breakpoints = np.array([s.start_s for s in self.segments] + [self.cycle_time_s])
        self._qd = rec.qd if rec.qd.shape[1] == 4 else np.gradient(rec.q, rec.t, axis=0)
        self._qdd = np.gradient(self._qd, rec.t, axis=0) if rec.t.size > 1 else 0 * self._qd

    @property
    def moves(self) -> list[_Segment]:
        return [s for s in self.segments if s.kind == "move"]

    def segment_index(self, t: Any, side: str = "right") -> Any:
        starts = np.array([s.start_s for s in self.segments])
        idx = np.searchsorted(starts, np.asarray(t), side=side) - 1  # type: ignore[call-overload]
        return np.clip(idx, 0, len(starts) - 1)

    def evaluate(self, t: Any, side: str = "right") -> tuple[Any, Any, Any, Any]:
        ta = np.asarray(t, dtype=np.float64)
        r = self.rec
        out = [
            np.stack([np.interp(ta, r.t, x[:, j]) for j in range(4)], -1)
            for x in (r.q, self._qd, self._qdd)
        ]
        return out[0], out[1], out[2], np.zeros_like(out[0])


def _cell(args: argparse.Namespace, rec: Any) -> Cell:
    """The cell: --cell, else the one attached to the recording."""
    if args.cell is not None:
        return cell_from(args)
    if rec.cell_toml is None:
        raise UsageError(f"{args.file}: the recording carries no cell; give --cell CELL")
    import tomllib

    from conebot.config import cell_from_mapping

    return cell_from_mapping(tomllib.loads(rec.cell_toml), source=f"{args.file} (recorded cell)")


def _text(r: dict[str, Any]) -> str:
    order = " → ".join(r["order"]) if r["order"] else "?"
    ev = ", ".join(f"{k} {n}" for k, n in sorted(r["events"].items())) or "none"
    return "\n".join(
        [
            f"recording {r['file']}: {r['source'] or 'run'} of {order} on cell {r['cell']}"
            + (f", driver {r['driver']}" if r["driver"] else "")
            + (f", order #{r['order_id']}" if r["order_id"] is not None else ""),
            f"  started {r['start']}; {r['duration_s']:.3f} s, {r['cycles']} cycles at "
            f"{r['rate_hz']:g} Hz ({r['readings']} readings): {r['outcome']}"
            + (f" ({r['reason']})" if r["reason"] else ""),
            "  tracking error max [deg]: "
            + ", ".join(f"{x:.4f}" for x in r["tracking_error_max_deg"]),
            f"  events: {ev}",
            "  messages: " + ", ".join(f"{t} {n}" for t, n in r["topics"].items()),
        ]
    )


def cmd_replay(args: argparse.Namespace) -> int:
    """``conebot replay FILE.mcap``: the run's report, and its pictures."""
    from conebot.cli.pictures import check_picture_flags, order_pictures
    from conebot.robot.recording import read_recording

    check_picture_flags(args)
    rec = read_recording(args.file)  # a bad file: InputError naming it, exit 2
    report = rec.report()
    text = _text(report)
    if args.plot or args.animate or args.html:
        cell = _cell(args, rec)
        if rec.t.size < 2:
            raise UsageError(f"{args.file}: {rec.t.size} reading(s): too short to draw")
        pictures = order_pictures(args, _Recorded(rec), cell, list(rec.people), None)  # type: ignore[arg-type]
        report["pictures"] = pictures
        text += "".join(f"\nwrote {p}" for p in pictures)
    emit(
        args,
        {
            k: (None if isinstance(v, float) and not math.isfinite(v) else v)
            for k, v in report.items()
        },
        text,
    )
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``replay`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "replay",
        help="a flight recording (.mcap of run, simulate or the shop): report and pictures",
        description=(
            "Read a recording that conebot run --record, conebot simulate --record or the shop "
            "wrote, and report the run from the file alone: when and how long, the control "
            "cycles, the largest tracking error per joint (|measured − the set point in "
            "force|), the events by kind and the messages per topic. --plot draws the measured "
            "joint profiles, --animate the arm as it moved (the people as they were seen). "
            "The cell is the one recorded in the file unless --cell is given. A file that is "
            "not a conebot recording is exit 2."
        ),
        epilog=(
            "examples:\n  conebot run vanilla --cell compact --record run.mcap\n"
            "  conebot replay run.mcap\n  conebot replay run.mcap --json\n"
            "  conebot replay run.mcap --plot run.png --animate run.gif"
        ),
    )
    p.add_argument("file", metavar="FILE.mcap", help="the recording")
    p.add_argument(
        "--cell",
        default=None,
        metavar="CELL",
        help="draw in this cell instead of the recorded one (file or shipped name)",
    )
    add_json(p)
    add_pictures(p)
    p.set_defaults(func=cmd_replay)
