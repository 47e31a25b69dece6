"""The loop's clocks (conebot.robot.clock) on a fake wall: time.monotonic and time.sleep are
replaced here, so the pacing arithmetic is checked exactly and nothing waits."""

from __future__ import annotations

import math
import threading

import pytest

from conebot.errors import InputError
from conebot.robot import clock as clock_module
from conebot.robot.clock import ManualClock, PacedClock, WallClock


class _Wall:
    """A wall clock that moves only when slept on (or stalled)."""

    def __init__(self) -> None:
        self.t, self.sleeps = 1000.0, list[float]()

    def monotonic(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.t += s


@pytest.fixture
def wall(monkeypatch: pytest.MonkeyPatch) -> _Wall:
    w = _Wall()
    monkeypatch.setattr(clock_module.time, "monotonic", w.monotonic)
    monkeypatch.setattr(clock_module.time, "sleep", w.sleep)
    return w


def test_wall_clock_seconds_are_wall_seconds_times_the_speed(wall: _Wall) -> None:
    c = WallClock(speed=4.0)
    wall.t += 0.5
    assert c.now() == 2.0
    c.sleep_until(6.0)  # 4 clock seconds ahead: 1 wall second
    assert wall.sleeps == [1.0] and c.now() == 6.0
    c.sleep_until(5.0)  # in the past: no sleep
    assert wall.sleeps == [1.0]


def test_a_manual_clock_moves_only_forward() -> None:
    c = ManualClock(t0=3.0)
    c.sleep_until(2.0)
    assert c.now() == 3.0
    c.advance(-1.0)
    assert c.now() == 3.0
    c.advance(0.25)
    c.sleep_until(4.0)
    assert c.now() == 4.0


def test_a_manual_clock_shared_by_threads_ends_at_the_latest_time() -> None:
    c = ManualClock()
    threads = [
        threading.Thread(target=lambda k=k: [c.sleep_until(k + i / 1000) for i in range(1000)])
        for k in range(4)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert c.now() == 3 + 999 / 1000


def test_a_paced_clock_sleeps_to_the_wall_and_rebases_after_a_stall(wall: _Wall) -> None:
    c = PacedClock(speed=2.0)
    c.sleep_until(1.0)  # 1 clock second at speed 2: half a wall second
    assert c.now() == 1.0 and wall.sleeps == [0.5]
    wall.t += 10.0  # the host stalls 10 s
    c.sleep_until(1.01)
    assert c.now() == 1.01 and c.late == 1 and wall.sleeps == [0.5]  # no sleep, re-based
    c.sleep_until(1.21)  # paced from the stall on, never a burst to catch up
    assert wall.sleeps[-1] == pytest.approx(0.1, abs=1e-12)
    wall.t += 0.04  # late by less than 50 ms: not counted, not re-based
    c.sleep_until(1.23)
    assert c.late == 1


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, math.inf, 1e4 + 1])
def test_a_speed_out_of_range_is_refused(speed: float) -> None:
    for make in (WallClock, PacedClock):
        with pytest.raises(InputError, match=r"speed .* 0 < speed ≤ 10000"):
            make(speed=speed)
