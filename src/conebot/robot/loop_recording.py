"""Recording a control-loop run: the :class:`~conebot.robot.loop.ControlLoop` callbacks that
write each reading, set point, people and event of one run to a
:class:`~conebot.robot.recorder.FlightRecorder` (the file and its topics: that module)."""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Mapping
from typing import Any

from conebot._validate import FloatArray
from conebot.errors import ConebotError
from conebot.robot.recorder import FlightRecorder


class LoopRecording:
    """The callbacks that record one :class:`~conebot.robot.loop.ControlLoop` run: pass
    :meth:`on_read`, :meth:`on_tick` and :meth:`on_event` to the loop (or call them from its
    own callbacks). A recorder that fails (a full disk) stops recording and says why in
    :attr:`failed`; it never stops the arm.

    Args:
        recorder: Where to write.
        period_s: The loop's control period [s].
        plan: The plan run (its segments become ``segment`` events), or None.
    """

    def __init__(self, recorder: FlightRecorder, period_s: float, plan: Any = None) -> None:
        self.rec, self.period_s, self.plan = recorder, period_s, plan
        self.cycles = 0
        """Set points written (the loop's cycles)."""
        self.failed = ""
        """Why recording stopped ("" while it works)."""
        self._t_read = 0.0
        self._started = False
        self._segment = -1
        self._starts = [] if plan is None else [seg.start_s for seg in plan.segments]

    def _guard(self, write: Callable[..., None], *args: Any) -> None:
        if self.failed:
            return
        try:
            write(*args)
        except (OSError, ConebotError) as exc:
            self.failed = f"{self.rec.path}: recording stopped ({exc})"

    def on_read(self, t_s: float, state: Any, q_ref: FloatArray) -> None:
        """A reading (``ControlLoop.on_read``): measured joints and frames; the first one
        also records the set point the arm is held at (the run's start)."""
        self._t_read = t_s
        self._guard(self._read, t_s, state, q_ref)

    def _read(self, t_s: float, state: Any, q_ref: FloatArray) -> None:
        if not self._started:
            self._started = True
            info = (
                {}
                if self.plan is None
                else {"planned_cycle_s": self.plan.cycle_time_s, "order": list(self.plan.order)}
            )
            self.rec.event(t_s, "start", info)
            self.rec.commanded(t_s, q_ref)
        kinds = {f.kind for f in state.faults}
        if "lost feedback" in kinds:
            self.rec.event(t_s, "lost feedback", {})
        elif kinds:  # a hard fault: the loop stops on it; the reading goes with the event
            self.rec.event(
                t_s, "fault reading", {"q_rad": state.q, "faults": [str(f) for f in state.faults]}
            )
        else:
            self.rec.measured(t_s, state.q, state.qd, state.effort)

    def on_tick(self, tick: Any) -> None:
        """A cycle (``ControlLoop.on_tick``): its set point, the people, the plan's segment."""
        self.cycles += 1
        self._guard(self._tick, tick)

    def _tick(self, tick: Any) -> None:
        t = self._t_read
        self.rec.commanded(t + self.period_s, tick.q_cmd)
        ssm, ppl = tick.ssm, tick.people
        self.rec.people(
            t,
            ppl.centers,
            ppl.radii,
            ppl.names,
            "" if ssm is None else ssm.binding,
            math.nan if ssm is None else ssm.protective_m,
        )
        if self.plan is not None:  # reached by the set point, at the end of the cycle
            k = max(0, bisect.bisect_right(self._starts, tick.sigma) - 1)  # Plan.segment_index
            if k != self._segment:
                self._segment = k
                seg = self.plan.segments[k]
                self.rec.event(
                    t + self.period_s,
                    "segment",
                    {
                        "index": k,
                        "label": seg.label,
                        "segment_kind": seg.kind,
                        "origin": seg.origin,
                        "target": seg.target,
                        "sigma": tick.sigma,
                    },
                )

    def on_event(self, kind: str, fields: Mapping[str, Any]) -> None:
        """A loop event (``ControlLoop.on_event``); ``end`` gets the cycle count."""
        t = float(fields.get("t_s", self._t_read))
        extra = {"cycles": self.cycles} if kind == "end" else {}
        self._guard(self.rec.event, t, kind, {**fields, **extra})
        if kind == "late":
            self.rec.late(float(fields["late_s"]))
