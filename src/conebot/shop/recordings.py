"""The shop's flight recordings: one MCAP file per order next to the database, the newest kept.

``<db folder>/<db stem>-recordings/order-<id>.mcap`` (:mod:`conebot.robot.recorder`): what the
arm did while it served that order, from its first reading to the end of the cycle or the stop
that ended it. A file appears when the order's run has ended (never half-written); beyond
``keep`` files the oldest orders' are deleted. ``keep = 0`` records nothing.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from conebot.errors import ConebotError, InputError
from conebot.model.cell import Cell
from conebot.robot.loop import LoopTick
from conebot.robot.loop_recording import LoopRecording
from conebot.robot.recorder import FlightRecorder
from conebot.trajectory.plan import Plan

DEFAULT_KEEP = 100
"""Recordings kept by default (about 40 MB of three-flavor orders at 100 Hz)."""
NAME = re.compile(r"order-(\d+)\.mcap")


class OrderRecording:
    """One order's run as the executor's loop feeds it: into ``hooks``, or nowhere (None).

    Args:
        hooks: The recorder's loop callbacks, or None.
        why: Why there is no recording ("" when the shop keeps none, or while recording).
    """

    def __init__(self, hooks: LoopRecording | None = None, why: str = "") -> None:
        self.hooks, self.why = hooks, why
        self.on_read = None if hooks is None else hooks.on_read
        """The loop's ``on_read`` (None when nothing is recorded)."""

    def tick(self, f: Callable[[LoopTick], None]) -> Callable[[LoopTick], None]:
        """The loop's ``on_tick``: ``f``, then the recorder."""
        if (h := self.hooks) is None:
            return f

        def both(t: LoopTick) -> None:
            f(t)
            h.on_tick(t)

        return both

    def event(
        self, f: Callable[[str, dict[str, Any]], None]
    ) -> Callable[[str, dict[str, Any]], None]:
        """The loop's ``on_event``: ``f``, then the recorder."""
        if (h := self.hooks) is None:
            return f

        def both(kind: str, fields: dict[str, Any]) -> None:
            f(kind, fields)
            h.on_event(kind, fields)

        return both

    def step(self, kind: str, fields: Mapping[str, Any]) -> None:
        """An order's new step or its ready, as an event (``OrderProgress``'s ``on_step``)."""
        if self.hooks is not None:
            self.hooks.on_event(kind, dict(fields))


NOT_RECORDED = OrderRecording()
"""A run recorded nowhere."""


class Recordings:
    """Where one shop's recordings live, and how many are kept.

    Args:
        folder: The folder (made when the first recording is written).
        keep: Recordings kept, ≥ 0 (0: none are made).

    Raises:
        InputError: A negative ``keep``.
    """

    def __init__(self, folder: str | Path, keep: int = DEFAULT_KEEP) -> None:
        if keep < 0:
            raise InputError.invalid("keep", keep, "≥ 0 recordings", "shop")
        self.folder, self.keep = Path(folder), int(keep)

    @classmethod
    def beside(cls, db: str | Path, keep: int = DEFAULT_KEEP) -> Recordings:
        """The recordings of the shop whose database is ``db``: ``<stem>-recordings``."""
        p = Path(db)
        return cls(p.parent / f"{p.stem}-recordings", keep)

    def path(self, order_id: int) -> Path:
        """Where order ``order_id``'s recording is (or would be)."""
        return self.folder / f"order-{int(order_id)}.mcap"

    def has(self, order_id: int) -> bool:
        """Whether order ``order_id`` has a recording."""
        return self.keep > 0 and self.path(order_id).is_file()

    def open(self, order_id: int, cell: Cell, **info: Any) -> FlightRecorder | None:
        """A recorder for order ``order_id`` (None when ``keep`` is 0).

        Raises:
            InputError: The folder cannot be made or written.
        """
        if self.keep == 0:
            return None
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{self.folder}: cannot make ({exc.strerror or exc})") from None
        return FlightRecorder(
            self.path(order_id), cell, info={"source": "shop", "order_id": int(order_id), **info}
        )

    def ids(self) -> list[int]:
        """The orders that have a recording, oldest first."""
        if not self.folder.is_dir():
            return []
        found = (NAME.fullmatch(p.name) for p in self.folder.iterdir())
        return sorted(int(m.group(1)) for m in found if m)

    def prune(self) -> list[int]:
        """Delete the oldest orders' recordings beyond ``keep``; returns their ids."""
        if self.keep == 0:
            return []
        old = self.ids()[: -self.keep]
        for oid in old:
            self.path(oid).unlink(missing_ok=True)
        return old

    def start(
        self, order_id: int, cell: Cell, plan: Plan, rate_hz: float, **info: Any
    ) -> OrderRecording:
        """Order ``order_id``'s run, recorded (or not, saying why when it cannot be: a
        recording that cannot be made never stops an order)."""
        try:
            rec = self.open(order_id, cell, order=list(plan.order), law=plan.law, **info)
        except ConebotError as exc:
            return OrderRecording(None, str(exc))
        return OrderRecording(None if rec is None else LoopRecording(rec, 1.0 / rate_hz, plan))

    def finish(self, run: OrderRecording) -> str:
        """Close a run's recording (it appears whole; a run that never read the arm leaves
        none) and prune; returns what went wrong ("" if nothing)."""
        hooks = run.hooks
        if hooks is None:
            return run.why
        why = hooks.failed
        try:
            path = hooks.rec.close()
            if not hooks.rec.counts["/joint_states"]:  # the run never read the arm
                path.unlink(missing_ok=True)
            self.prune()
        except (OSError, ConebotError) as exc:
            why = why or f"{hooks.rec.path}: {exc}"
        return why
