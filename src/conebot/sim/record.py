"""A MuJoCo replay (:class:`~conebot.sim.replay.SimResult`) as a flight recording.

Recorded at the cell's control rate (``[driver] rate_hz``), not at every 1 ms step: the same
rate a ``conebot run`` of the order is recorded at, so that the two files compare sample for
sample, at a tenth of the size. Each sample is a step of the simulation: ``/joint_states`` the
simulated q with the commanded torque as effort, ``/joint_commands`` the plan's q at the
same time (the servo's reference then), the people where their tracks have them. The events:
``start``, a ``segment`` at every step of the plan (the replay follows plan time exactly),
every ``contact`` interval, and ``end`` with the verdict. Time: the recorder's start (now)
plus the simulated time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from conebot.model.shapes import MovingSphere
from conebot.robot.recorder import FlightRecorder
from conebot.sim.replay import SimResult
from conebot.trajectory.plan import Plan


def sample_steps(res: SimResult, rate_hz: float) -> np.ndarray:
    """Indices of the steps recorded at ``rate_hz`` (every ``1 / rate_hz`` s, and the last)."""
    dt = float(res.t[1] - res.t[0]) if res.t.size > 1 else 1.0
    every = max(1, round(1.0 / (rate_hz * dt)))
    idx = np.arange(0, res.t.size, every)
    return idx if idx[-1] == res.t.size - 1 else np.append(idx, res.t.size - 1)


def record_simulation(
    rec: FlightRecorder, res: SimResult, plan: Plan, people: Sequence[MovingSphere] = ()
) -> None:
    """Write a simulation into ``rec`` (see the module docstring); ``rec`` stays open."""
    rec.event(
        0.0,
        "start",
        {"planned_cycle_s": plan.cycle_time_s, "order": list(plan.order), "control": res.control},
    )
    idx = sample_steps(res, rec.cell.driver.rate_hz)
    events = sorted(
        [
            (
                seg.start_s,
                "segment",
                {
                    "index": i,
                    "label": seg.label,
                    "segment_kind": seg.kind,
                    "origin": seg.origin,
                    "target": seg.target,
                    "sigma": seg.start_s,
                },
            )
            for i, seg in enumerate(plan.segments)
        ]
        + [(c.start_s, "contact", _fields(c)) for c in res.contacts],
        key=lambda e: e[0],
    )
    m = 0
    for k in idx.tolist():
        t = float(res.t[k])
        while m < len(events) and events[m][0] <= t + 1e-12:  # in time order, at their step
            rec.event(t, events[m][1], events[m][2])
            m += 1
        rec.commanded(t, res.q_ref[k])
        rec.measured(t, res.q[k], None, res.tau[k])
        on = [p for p in people if bool(p.active(t))]
        if on:
            rec.people(
                t,
                np.array([p.position(t) for p in on]).reshape(-1, 3),
                np.array([p.radius for p in on]),
                [p.name for p in on],
            )
    rec.event(
        float(res.t[-1]),
        "end",
        {
            "outcome": res.verdict,
            "reason": "",
            "cycles": int(idx.size),
            "tilt_max_deg": res.tilt_max_deg,
            "tracking_error_max_rad": res.tracking_error_rad,
        },
    )


def _fields(c: Any) -> dict[str, Any]:
    return {
        "geom1": c.geom1,
        "geom2": c.geom2,
        "end_s": c.end_s,
        "min_distance_m": c.min_distance_m,
    }
