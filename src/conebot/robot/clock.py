"""Clocks for the control loop and the drivers: wall time, scaled wall time, a manual clock.

A clock has :meth:`~Clock.now` (seconds, monotonic) and :meth:`~Clock.sleep_until`. Real
motors need :class:`WallClock` at speed 1; the twin and the ideal driver run on any clock:
a :class:`WallClock` with ``speed > 1`` (a demo faster than real time) or a
:class:`ManualClock` whose ``sleep_until`` just sets the time (tests: the loop and the
physics in lock step, as fast as the CPU allows).
"""

from __future__ import annotations

import math
import threading
import time
from typing import Protocol

from conebot.errors import InputError


class Clock(Protocol):
    """A monotonic clock the loop paces itself by."""

    def now(self) -> float:
        """The time [s]."""

    def sleep_until(self, t: float) -> None:
        """Return at (or as soon as possible after) time ``t`` [s]."""


class WallClock:
    """Monotonic wall time, optionally faster: ``speed`` clock seconds per wall second.

    Example:
        >>> c = WallClock(speed=1000.0)
        >>> t0 = c.now(); c.sleep_until(t0 + 1.0); c.now() - t0 >= 1.0
        True
    """

    def __init__(self, speed: float = 1.0) -> None:
        if not (math.isfinite(speed) and 0 < speed <= 1e4):
            raise InputError.invalid("speed", speed, "0 < speed ≤ 10000", "clock")
        self.speed = float(speed)
        self._wall0 = time.monotonic()

    def now(self) -> float:
        """Clock seconds since the clock was made."""
        return (time.monotonic() - self._wall0) * self.speed

    def sleep_until(self, t: float) -> None:
        """Sleep (wall time) until the clock reads ``t``."""
        while True:
            ahead = (t - self.now()) / self.speed
            if ahead <= 0:
                return
            time.sleep(ahead)


class ManualClock:
    """A clock that moves only when told: ``sleep_until(t)`` sets it to ``t`` (never back).

    Thread-safe; ``advance(dt)`` moves it by ``dt``.

    Example:
        >>> c = ManualClock(); c.sleep_until(2.5); c.now()
        2.5
    """

    def __init__(self, t0: float = 0.0) -> None:
        self._t = float(t0)
        self._lock = threading.Lock()

    def now(self) -> float:
        """The time [s]."""
        return self._t

    def sleep_until(self, t: float) -> None:
        """Set the time to ``t`` if that is later."""
        with self._lock:
            self._t = max(self._t, float(t))

    def advance(self, dt: float) -> None:
        """Move the time on by ``dt`` ≥ 0 [s]."""
        self.sleep_until(self._t + max(0.0, float(dt)))


class PacedClock(ManualClock):
    """A manual clock that paces itself by the wall: ``sleep_until(t)`` sets the time to ``t``
    and sleeps until wall time has caught up at ``speed`` clock seconds per wall second.

    For the twin and the ideal driver: their physics advances only to the clock's time, so
    the loop and the arm stay in lock step whatever the host does; a host too slow for the
    speed runs the arm slower (never in bursts: a cycle that comes late re-bases the pacing
    instead of catching up).

    Example:
        >>> c = PacedClock(speed=1000.0); c.sleep_until(0.5); c.now()
        0.5
    """

    def __init__(self, speed: float = 1.0, t0: float = 0.0) -> None:
        super().__init__(t0)
        if not (math.isfinite(speed) and 0 < speed <= 1e4):
            raise InputError.invalid("speed", speed, "0 < speed ≤ 10000", "clock")
        self.speed = float(speed)
        self._ref = (time.monotonic(), float(t0))
        self.late = 0
        """Times a sleep found the wall already past its time by over 50 ms (re-based)."""

    def sleep_until(self, t: float) -> None:
        """Set the time to ``t`` and sleep until the wall reaches it (at ``speed``)."""
        super().sleep_until(t)
        wall0, t_ref = self._ref
        ahead = wall0 + (self._t - t_ref) / self.speed - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
        elif ahead < -0.05:  # behind: re-base, never burst to catch up
            self._ref = (time.monotonic(), self._t)
            self.late += 1
