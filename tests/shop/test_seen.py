"""What the executor's loop sees of the people feed (conebot.shop.seen), on an injected clock:
radii grown by the frame's age, a stale feed as a reason to stop, and the closed loop braking
to a stop when the frames stop coming and going on when they come back."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.planning import plan_order
from conebot.robot import IdealDriver, ManualClock
from conebot.robot.loop import ControlLoop
from conebot.safety.ssm import STALE
from conebot.shop.people import PeopleFeed
from conebot.shop.seen import grown_by_age, seen_people

CELL = load_cell("compact")
PLAN = plan_order(["vanilla"], CELL)
STOP_WITHIN_S = 3.0
"""The arm is at rest this long after the people data went stale at the latest [s] (the
live shop test's requirement, here measured on the loop's clock, not the host's)."""


def _frame(t: float, *people: tuple[str, list[float], float]) -> dict[str, object]:
    return {
        "people": [{"id": n, "position": p, "radius": r, "timestamp": t} for n, p, r in people],
        "timestamp": t,
    }


def test_a_frame_grows_by_the_larger_speed_times_its_age() -> None:
    params = dataclasses.replace(
        CELL.ssm, human_speed_mps=1.6, human_speed_near_mps=2.0, speed_uncertainty_mps=0.25
    )
    feed = PeopleFeed(params)
    feed.post(_frame(10.0, ("a", [1.0, 0.0, 0.5], 0.2), ("b", [2.0, 0.0, 0.5], 0.1)), 10.0)
    feed.post(_frame(10.05, ("a", [1.0, 0.0, 0.5], 0.2), ("b", [2.15, 0.0, 0.5], 0.1)), 10.05)
    frame = feed.latest()
    assert frame is not None
    # a stands (2.0 m/s, the near speed, is larger); b walked 0.15 m in 50 ms: 3 m/s + 0.25
    np.testing.assert_allclose(
        grown_by_age(frame, params, 10.09), [2.0 * 0.04, 3.25 * 0.04], rtol=1e-9
    )
    np.testing.assert_array_equal(grown_by_age(frame, params, 10.0), [0.0, 0.0])  # never < 0
    seen = seen_people(feed, params, 10.09)
    assert seen.stop == "" and seen.names == ("a", "b")
    np.testing.assert_allclose(seen.radii, [0.2 + 0.08, 0.1 + 0.13], rtol=1e-9)
    np.testing.assert_allclose(seen.speeds, [0.0, 3.0], rtol=1e-9)


def test_a_stale_feed_is_a_reason_to_stop_and_no_feed_is_nobody_unless_required() -> None:
    params = CELL.ssm
    assert seen_people(PeopleFeed(params), params, 5.0).stop == ""
    assert len(seen_people(PeopleFeed(params), params, 5.0).radii) == 0
    assert seen_people(PeopleFeed(params, required=True), params, 5.0).stop == STALE
    feed = PeopleFeed(params)
    feed.post(_frame(5.0), 5.0)
    assert seen_people(feed, params, 5.0 + params.stale_after_s).stop == ""  # just in time
    assert seen_people(feed, params, 5.0 + params.stale_after_s + 1e-6).stop == STALE


@pytest.mark.parametrize("t_quiet", [0.5, 3.0, 6.0])  # in a move, braking; and in a dwell
def test_people_data_that_stops_arriving_stops_the_arm_on_the_loops_clock(t_quiet: float) -> None:
    """Frames stop at ``t_quiet`` and come back 2 s later; the clock is a ManualClock."""
    t_back = t_quiet + 2.0
    clock = ManualClock()
    driver = IdealDriver(CELL, clock=clock)
    driver.connect()
    feed = PeopleFeed(CELL.ssm)

    def people(t: float):  # type: ignore[no-untyped-def]
        if t < t_quiet or t >= t_back:  # an empty frame each cycle: nobody in the cell
            feed.post(_frame(t), t)
        return seen_people(feed, CELL.ssm, t)

    events: list[dict[str, object]] = []
    run = ControlLoop(
        driver,
        CELL,
        clock,
        people=people,
        on_event=lambda kind, f: events.append(f) if kind == "ssm" else None,
    )
    r = run.run(PLAN)
    assert r.outcome == "done"
    t, rate, cmd = np.array(r.trace_t), np.array(r.trace_rate), np.array(r.trace_cmd)
    period, stale = 1.0 / driver.rate_hz, CELL.ssm.stale_after_s
    fresh = (t > t_quiet - 0.2) & (t < t_quiet + stale - period)  # the last frame still young
    assert np.all(rate[fresh] == 1.0), rate[fresh]
    at_rest = np.flatnonzero((t > t_quiet) & (rate == 0.0))
    assert at_rest.size and t[at_rest[0]] < t_quiet + stale + STOP_WITHIN_S
    held = (t >= t[at_rest[0]]) & (t < t_back)
    assert np.all(rate[held] == 0.0)
    np.testing.assert_array_equal(cmd[held], np.broadcast_to(cmd[held][0], cmd[held].shape))
    stops = [e for e in events if e["event"] == "stop"]
    assert [e["who"] for e in stops] == [STALE]
    assert t_quiet + stale < float(stops[0]["t_s"]) <= t_back  # type: ignore[arg-type]
    assert any(e["event"] == "resume" and float(e["t_s"]) >= t_back for e in events)  # type: ignore[arg-type]
