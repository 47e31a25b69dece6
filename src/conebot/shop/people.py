"""The live people feed: what a vision system posts (``POST /api/people``), checked and kept.

One post is one frame: every person tracked at that moment (those missing have left). Each
person has an ``id``, a ``position`` [x, y, z] in the cell's base frame [m], a ``radius`` [m]
(already inflated by the tracker's uncertainty) and a ``timestamp`` (Unix time [s], the
moment the camera saw them); a frame with nobody in it carries a top-level ``timestamp``.
A person's own speed is measured from their previous frame (ISO/TS 15066 allows the measured
speed; the monitor takes the larger of it and the model's). Data older than the cell's
``ssm.stale_after_s`` is refused when posted and, when it stops arriving, is stale: the
executor brakes the arm to a stop.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.planning.cell import SsmParams
from conebot.shop.web import json_object

MAX_PEOPLE = 50
"""Most people in one frame."""
MAX_COORD_M = 100.0
"""Largest |coordinate| of a person [m]."""
MAX_RADIUS_M = 5.0
"""Largest person radius [m]."""
FUTURE_TOLERANCE_S = 0.5
"""A timestamp may be this far ahead of the server's clock (clock skew) [s]."""
MAX_ID_CHARS = 64
WHERE = "POST /api/people"


@dataclass(frozen=True, slots=True)
class Frame:
    """The people seen at one moment.

    Attributes:
        t: When they were seen (the oldest person timestamp, Unix time) [s].
        names: Track ids (K,).
        centers: Positions (K, 3) [m].
        radii: Radii (K,) [m].
        speeds: Measured speeds from the previous frame (K,) [m/s] (0 for a new track).
        received: When the server got it (Unix time) [s].
    """

    t: float
    names: tuple[str, ...]
    centers: FloatArray
    radii: FloatArray
    speeds: tuple[float, ...]
    received: float


def _number(v: Any, field: str, allowed: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not (
            math.isfinite(float(v)) and lo <= float(v) <= hi):  # fmt: skip
        raise InputError.invalid(field, v, allowed, WHERE)
    return float(v)


def parse_frame(body: Any, now: float, params: SsmParams,
                previous: Frame | None = None) -> Frame:  # fmt: skip
    """Check one posted frame; measure each person's speed against the previous frame.

    Args:
        body: The parsed JSON: ``{"people": [{"id", "position", "radius", "timestamp"}],
            "timestamp"?}``.
        now: The server's clock (Unix time) [s].
        params: The cell's SSM parameters (staleness).
        previous: The last accepted frame, or None.

    Raises:
        InputError: Naming the field, the value as posted and what is allowed.
    """
    body = json_object(body, "body", ("people", "timestamp"), 'an object {"people": [...]}',
                       WHERE)  # fmt: skip
    people = body.get("people")
    if not isinstance(people, list) or len(people) > MAX_PEOPLE:
        raise InputError.invalid("people", people, f"a list of 0 to {MAX_PEOPLE} people", WHERE)
    old = now - params.stale_after_s
    when = f"Unix time [s] within {params.stale_after_s:g} s of the server's clock"
    stamps = []
    if "timestamp" in body:
        stamps.append(_number(body["timestamp"], "timestamp", when, old,
                              now + FUTURE_TOLERANCE_S))  # fmt: skip
    elif not people:
        raise InputError.invalid("timestamp", None, f"{when} (an empty frame needs one)", WHERE)
    names, centers, radii = [], [], []
    for i, p in enumerate(people):
        f = f"people[{i}]"
        p = json_object(p, f, ("id", "position", "radius", "timestamp"),
                        "an object with id, position, radius, timestamp", WHERE)  # fmt: skip
        pid = p.get("id")
        if isinstance(pid, int) and not isinstance(pid, bool):
            pid = str(pid)
        if not isinstance(pid, str) or not 0 < len(pid) <= MAX_ID_CHARS or pid in names:
            raise InputError.invalid(f"{f}.id", p.get("id"),
                                     f"a unique string of 1 to {MAX_ID_CHARS} characters",
                                     WHERE)  # fmt: skip
        pos = p.get("position")
        if not isinstance(pos, list) or len(pos) != 3:
            raise InputError.invalid(f"{f}.position", pos, "[x, y, z] in metres", WHERE)
        xyz = [_number(v, f"{f}.position[{k}]", f"finite, |x| ≤ {MAX_COORD_M:g} m",
                       -MAX_COORD_M, MAX_COORD_M) for k, v in enumerate(pos)]  # fmt: skip
        r = _number(p.get("radius"), f"{f}.radius", f"0 < r ≤ {MAX_RADIUS_M:g} m", 0.0,
                    MAX_RADIUS_M)  # fmt: skip
        if r <= 0:
            raise InputError.invalid(f"{f}.radius", p.get("radius"),
                                     f"0 < r ≤ {MAX_RADIUS_M:g} m", WHERE)  # fmt: skip
        stamps.append(_number(p.get("timestamp"), f"{f}.timestamp", when, old,
                              now + FUTURE_TOLERANCE_S))  # fmt: skip
        names.append(pid)
        centers.append(xyz)
        radii.append(r)
    c = np.array(centers, dtype=np.float64).reshape(-1, 3)
    t = min(stamps)
    speeds = []
    for name, x in zip(names, c, strict=True):
        v = 0.0
        if previous is not None and name in previous.names and t > previous.t:
            x0 = previous.centers[previous.names.index(name)]
            v = float(np.linalg.norm(x - x0)) / (t - previous.t)
        speeds.append(v)
    return Frame(t, tuple(names), c, np.array(radii, dtype=np.float64), tuple(speeds), now)


class PeopleFeed:
    """The newest frame, shared by the API (writer) and the executor (reader).

    Args:
        params: The cell's SSM parameters (``stale_after_s``).
        required: Whether the arm may move before any frame arrived. Without it the arm runs
            until the first frame; from then on a feed that stops stops the arm.
    """

    def __init__(self, params: SsmParams, required: bool = False) -> None:
        self.params, self.required = params, required
        self._lock = threading.Lock()
        self._frame: Frame | None = None
        self.frames = 0

    def post(self, body: Any, now: float) -> Frame:
        """Check and keep a posted frame (see :func:`parse_frame`); returns it."""
        with self._lock:
            prev = self._frame
        frame = parse_frame(body, now, self.params, prev)
        with self._lock:
            if self._frame is None or frame.t >= self._frame.t:  # late frames are dropped
                self._frame = frame
            self.frames += 1
        return frame

    def latest(self) -> Frame | None:
        """The newest frame, or None."""
        with self._lock:
            return self._frame

    def stale(self, now: float) -> bool:
        """Whether the arm must stop for want of fresh data at time ``now`` [s]."""
        f = self.latest()
        if f is None:
            return self.required
        return now - f.t > self.params.stale_after_s
