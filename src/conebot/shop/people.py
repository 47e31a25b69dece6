"""The live people feed: what a vision system posts (``POST /api/people``), checked and kept.

One post is one frame: every person tracked at that moment (those missing have left). Each
person has an ``id``, a ``position`` [x, y, z] in the cell's base frame [m], a ``radius`` [m]
(already inflated by the tracker's uncertainty) and a ``timestamp`` (Unix time [s], the
moment the camera saw them); a frame with nobody in it carries a top-level ``timestamp``.
A person's own speed is measured from their previous frame (ISO/TS 15066 allows the measured
speed; the monitor takes the larger of it and the model's). Data older than the cell's sensor
period × N (``[ssm] sensor_period_s × stale_periods``, :attr:`SsmParams.stale_after_s
<conebot.model.cell.SsmParams.stale_after_s>`: 3 periods of a 30 Hz tracker by default; a
10 Hz tracker sets ``sensor_period_s = 0.1``) is refused when posted and, when no newer frame
arrives, is stale: the executor brakes the arm to a stop. That one age decides both.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.cell import SsmParams
from conebot.shop.models import PeopleFrameIn, validated

FUTURE_TOLERANCE_S = 0.5
"""A timestamp may be this far ahead of the server's clock (clock skew) [s]."""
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


def parse_frame(body: Any, now: float, params: SsmParams, previous: Frame | None = None) -> Frame:
    """Check one posted frame; measure each person's speed against the previous frame.

    Args:
        body: The parsed JSON, ``{"people": [{"id", "position", "radius", "timestamp"}],
            "timestamp"?}``, or a :class:`~conebot.shop.models.PeopleFrameIn`.
        now: The server's clock (Unix time) [s].
        params: The cell's SSM parameters (staleness).
        previous: The last accepted frame, or None.

    Raises:
        InputError: Naming the field, the value as posted and what is allowed.
    """
    frame = validated(PeopleFrameIn, body, WHERE)
    old = now - params.stale_after_s
    when = (
        f"Unix time [s] within {params.stale_after_s:g} s (ssm.sensor_period_s × "
        "ssm.stale_periods) of the server's clock"
    )
    stamped = [("timestamp", frame.timestamp)] if frame.timestamp is not None else []
    if not stamped and not frame.people:
        raise InputError.invalid("timestamp", None, f"{when} (an empty frame needs one)", WHERE)
    stamped += [(f"people[{i}].timestamp", p.timestamp) for i, p in enumerate(frame.people)]
    for field, t in stamped:
        if not old <= t <= now + FUTURE_TOLERANCE_S:
            raise InputError.invalid(field, t, when, WHERE)
    names = [p.id for p in frame.people]
    for i, pid in enumerate(names):
        if pid in names[:i]:
            raise InputError.invalid(
                f"people[{i}].id", pid, "an id no other person in the frame has", WHERE
            )
    centers = [p.position for p in frame.people]
    radii = [p.radius for p in frame.people]
    stamps = [t for _, t in stamped]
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
