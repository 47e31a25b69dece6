"""The plan as the speed-and-separation monitor re-timed it: its ticks, events and stops.

:func:`~conebot.safety.ssm.monitor_plan` returns a :class:`SafePlan`: the original plan's path,
followed at the rate the monitor allowed, with one row per tick and the log of its
slow-downs, stops and resumptions (:class:`SsmEvent`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.trajectory.plan import Plan

EventKind = Literal["slowdown", "stop", "resume", "full-speed"]
STOP_MERGE_S = 1.0
"""A stop this soon after a resume [s] continues the same stop episode (see
:meth:`SafePlan.stop_episodes`)."""


@dataclass(frozen=True, slots=True)
class SsmEvent:
    """A change of the monitor's behaviour at real time ``t_s``."""

    kind: EventKind
    t_s: float
    plan_time_s: float
    separation_m: float
    protective_distance_m: float
    obstacle: str


@dataclass(frozen=True, slots=True)
class SafePlan:
    """A plan re-timed by the monitor.

    Attributes:
        plan: The original plan (its path is followed exactly).
        t: Real times of the ticks (N,) [s].
        sigma: Plan time reached at each tick (N,) [s].
        rate: dσ/dt at each tick (N,).
        separation_m: Distance from the arm to the binding person at each tick (N,) [m]:
            the one who allows the smallest rate, who need not be the nearest (a faster
            person farther away can bind), so comparing the nearest person's distance with
            these columns shows false breaches; inf: nobody there.
        protective_m: The binding person's S_p at each tick (N,) [m] (of a standing arm:
            speed 0), not the nearest person's.
        events: Slow-down / stop / resume log.
        cycle_time_s: Real duration of the cycle [s].
        delay_s: Added time over the plan [s].
    """

    plan: Plan
    t: FloatArray
    sigma: FloatArray
    rate: FloatArray
    separation_m: FloatArray
    protective_m: FloatArray
    events: tuple[SsmEvent, ...]
    cycle_time_s: float
    delay_s: float

    def stop_episodes(self, merge_s: float = STOP_MERGE_S) -> tuple[SsmEvent, ...]:
        """The first stop of each protective-stop episode: a stop less than ``merge_s`` after
        the last resume continues the episode (an arm creeping past a person who stands at
        the edge of S_p stops, resumes and stops again every few ticks)."""
        out: list[SsmEvent] = []
        resumed = -math.inf
        for e in self.events:
            if e.kind == "stop" and (not out or e.t_s - resumed >= merge_s):
                out.append(e)
            elif e.kind == "resume":
                resumed = e.t_s
        return tuple(out)

    def configuration_at(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Configuration (..., 4) and plan time σ at real times t (linear in σ between ticks).

        (Not ``evaluate``: :meth:`Plan.evaluate` returns q and its derivatives in plan time.)
        """
        sig = np.interp(np.asarray(t, dtype=np.float64), self.t, self.sigma)
        return self.plan.evaluate(sig)[0], sig


def safe_plan_of(plan: Plan, t: FloatArray, rows: FloatArray, events: list[SsmEvent]) -> SafePlan:
    """The monitored plan from the ticks' times (N,) and kernel output rows (N, 8)."""
    return SafePlan(
        plan=plan,
        t=t,
        sigma=rows[:, 0].copy(),
        rate=rows[:, 1].copy(),
        separation_m=rows[:, 2].copy(),
        protective_m=rows[:, 3].copy(),
        events=tuple(events),
        cycle_time_s=float(t[-1]),
        delay_s=float(t[-1]) - plan.cycle_time_s,
    )
