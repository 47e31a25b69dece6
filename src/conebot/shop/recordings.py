"""The shop's flight recordings: one MCAP file per order next to the database, the newest kept.

``<db folder>/<db stem>-recordings/order-<id>.mcap`` (:mod:`conebot.robot.recorder`): what the
arm did while it served that order, from its first reading to the end of the cycle or the stop
that ended it. A file appears when the order's run has ended (never half-written); beyond
``keep`` files the oldest orders' are deleted. ``keep = 0`` records nothing.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from conebot.errors import ConebotError, InputError
from conebot.planning.cell import Cell
from conebot.planning.plan import Plan
from conebot.robot.recorder import FlightRecorder, LoopRecording

DEFAULT_KEEP = 100
"""Recordings kept by default (about 40 MB of three-flavor orders at 100 Hz)."""
NAME = re.compile(r"order-(\d+)\.mcap")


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
        return FlightRecorder(self.path(order_id), cell,
                              info={"source": "shop", "order_id": int(order_id), **info})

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

    def start(self, order_id: int, cell: Cell, plan: Plan, rate_hz: float,
              **info: Any) -> tuple[LoopRecording | None, str]:  # fmt: skip
        """The loop callbacks recording order ``order_id``'s run, and why there are none
        ("" when recording, or when ``keep`` is 0): a recording that cannot be made never
        stops an order."""
        try:
            rec = self.open(order_id, cell, order=list(plan.order), law=plan.law, **info)
        except ConebotError as exc:
            return None, str(exc)
        return (None if rec is None else LoopRecording(rec, 1.0 / rate_hz, plan)), ""

    def finish(self, hooks: LoopRecording | None) -> str:
        """Close a run's recording (it appears whole; a run that never read the arm leaves
        none) and prune; returns what went wrong."""
        if hooks is None:
            return ""
        why = hooks.failed
        try:
            path = hooks.rec.close()
            if not hooks.rec.counts["/joint_states"]:  # the run never read the arm
                path.unlink(missing_ok=True)
            self.prune()
        except (OSError, ConebotError) as exc:
            why = why or f"{hooks.rec.path}: {exc}"
        return why
