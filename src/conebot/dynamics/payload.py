"""The payload an order's cone carries over its timeline.

:func:`payload_schedule` follows the plan's timeline: nothing until the cone is picked up
(carried from the start of the cone dwell), then each flavor's portion grows linearly over its
dispensing dwell, and the full cone is carried until the end of the hand-over dwell. Where a
station has no dwell, the change happens as the arm leaves it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.model.inertia import Payload

NON_CUSTOMER = ("home", "cone", "customer")
"""Stations that are not flavors (no portion is dispensed there)."""


class _Segment(Protocol):
    @property
    def kind(self) -> str: ...
    @property
    def start_s(self) -> float: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def origin(self) -> str: ...
    @property
    def target(self) -> str: ...
    @property
    def move(self) -> Any: ...


class Timeline(Protocol):
    """What these checks read of a plan (:class:`conebot.trajectory.plan.Plan` is one)."""

    @property
    def segments(self) -> Sequence[_Segment]:
        """The timeline: moves and dwells, back to back."""
        ...

    @property
    def breakpoints(self) -> FloatArray:
        """Segment boundaries and law breakpoints [s]."""
        ...

    @property
    def cycle_time_s(self) -> float:
        """When the motion ends [s]."""
        ...

    def evaluate(
        self, t: ArrayLike, side: Any = "right"
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """q, q̇, q̈, q⃛ at times t, each (..., 4)."""
        ...


def payload_pieces(plan: Timeline, payload: Payload) -> list[tuple[float, float, float, float]]:
    """``(t0, t1, m0, m1)`` per segment: the payload [kg] runs linearly from m0 to m1."""
    m, out = 0.0, []
    dwelt = False
    for seg in plan.segments:
        t0, t1 = seg.start_s, seg.start_s + seg.duration_s
        if seg.kind == "move":
            if seg.origin != "via" and not dwelt:  # a station without a dwell
                m = _leave(seg.origin, m, payload)
            dwelt = False
            out.append((t0, t1, m, m))
            continue
        st, dwelt = seg.target, True
        if st == "cone":
            m = payload.cone_mass
            out.append((t0, t1, m, m))
        elif st in NON_CUSTOMER:
            out.append((t0, t1, m, m))
            if st == "customer":
                m = 0.0
        else:
            out.append((t0, t1, m, m + payload.portion(st)))
            m += payload.portion(st)
    return out


def _leave(station: str, m: float, payload: Payload) -> float:
    if station == "cone":
        return payload.cone_mass
    if station == "customer":
        return 0.0
    if station == "home":
        return m
    return m + payload.portion(station)


def payload_schedule(plan: Timeline, payload: Payload, t: ArrayLike) -> FloatArray:
    """Payload [kg] at times t (any shape); at an instant where it changes, the larger."""
    ta = np.asarray(t, dtype=np.float64)
    pieces = np.array(payload_pieces(plan, payload), dtype=np.float64).reshape(-1, 4)
    t0, t1, m0, m1 = (pieces[:, k] for k in range(4))  # all pieces against all times at once
    x = ta[..., None]
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(t1 > t0, np.clip((x - t0) / (t1 - t0), 0.0, 1.0), 1.0)
    mass = np.where((x >= t0) & (x <= t1), m0 + (m1 - m0) * frac, 0.0)
    out: FloatArray = np.max(mass, axis=-1, initial=0.0)
    return out
