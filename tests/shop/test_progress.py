"""An order's progress (conebot.shop.progress) driven by the real control loop on a
ManualClock: each step stored once and in route order, the ready when the arm rests at the
customer with the delay the people caused, every SSM stop counted from the loop's events."""

from __future__ import annotations

import math
import types
from typing import Any

import pytest

from conebot.config import load_cell
from conebot.planning import plan_order
from conebot.robot import IdealDriver, ManualClock
from conebot.robot.loop import ControlLoop, People
from conebot.safety.ssm import STALE
from conebot.shop.progress import OrderProgress, log_loop_event

FLAVORS = ("vanilla", "mango")


class _Store:
    def __init__(self) -> None:
        self.changes: list[tuple[str, dict[str, Any]]] = []
        self.logs: list[tuple[str, Any, dict[str, Any]]] = []

    def transition(self, oid: int, frm: Any, to: str, now: float, **kw: Any) -> bool:
        assert oid == 5 and frm == ("preparing",)
        self.changes.append((to, kw))
        return True

    def log(self, kind: str, now: float, oid: Any = None, **kw: Any) -> int:
        self.logs.append((kind, oid, kw))
        return 0


def _run(stale: list[tuple[float, float]]) -> tuple[_Store, OrderProgress, Any, Any]:
    """The order made with the people data stale in each (from, to) window [s]."""
    cell = load_cell("compact")
    plan = plan_order(list(FLAVORS), cell)
    order = types.SimpleNamespace(id=5, flavors=FLAVORS)  # what OrderProgress reads of one
    store = _Store()
    notified = []
    progress = OrderProgress(
        store,
        order,
        plan,  # type: ignore[arg-type]
        lambda: notified.append(1),
    )
    clock = ManualClock()
    driver = IdealDriver(cell, clock=clock)
    driver.connect()

    def people(t: float) -> People:
        return People(stop=STALE) if any(a <= t < b for a, b in stale) else People()

    loop = ControlLoop(
        driver,
        cell,
        clock,
        people=people,
        on_tick=progress.on_tick,
        on_event=progress.counting(lambda k, f: None),
    )
    result = loop.run(plan)
    progress.done()
    assert result.outcome == "done" and notified
    return store, progress, plan, result


def test_steps_in_route_order_then_one_ready_with_no_delay() -> None:
    store, progress, plan, _ = _run([])
    steps = [kw["step"] for to, kw in store.changes if to == "preparing"]
    assert steps == ["cone", "flavor 1: vanilla", "flavor 2: mango", "handing over"]
    ready = [kw for to, kw in store.changes if to == "ready"]
    assert len(ready) == 1 and ready[0]["ssm_stops"] == 0
    assert ready[0]["delay_s"] == pytest.approx(0.0, abs=0.02)  # within a control cycle
    assert ready[0]["cycle_s"] == plan.cycle_time_s and progress.status == "ready"
    assert store.changes[-1][0] == "ready"  # nothing stored after it ("returning home")


def test_two_stops_are_counted_and_delay_the_ready() -> None:
    """Stale data in the first move, and from late in the vanilla dwell into the next move
    (σ goes on through the dwell; the arm stops where the move starts)."""
    windows = [(0.3, 1.3), (8.0, 9.0)]
    store, progress, _, result = _run(windows)
    ready = next(kw for to, kw in store.changes if to == "ready")
    events = result.ssm_events
    stops = [e for e in events if e.kind == "stop"]
    assert ready["ssm_stops"] == progress.stops == len(stops) == 2
    resumes = [e for e in events if e.kind == "resume"]
    at_rest = sum(r.t_s - s.t_s for s, r in zip(stops, resumes, strict=True))
    # the delay is at least the time at rest and at most the time without data
    assert at_rest < ready["delay_s"] <= sum(b - a for a, b in windows) + 1e-9


def test_loop_events_go_to_the_ssm_and_arm_logs() -> None:
    store = _Store()
    log_loop_event(
        store,
        5,
        "ssm",
        {
            "event": "stop",
            "t_s": 2.0,
            "plan_time_s": 1.5,  # type: ignore[arg-type]
            "separation_m": math.nan,
            "protective_m": 0.23,
            "who": STALE,
        },
    )
    log_loop_event(store, None, "estop", {"t_s": 3.0, "sigma": 2.5, "release": False})  # type: ignore[arg-type]
    assert store.logs == [
        (
            "ssm",
            5,
            {
                "event": "stop",
                "cycle_t_s": 2.0,
                "plan_time_s": 1.5,
                "separation_m": None,
                "protective_m": 0.23,
                "who": STALE,
            },
        ),
        ("arm", None, {"event": "estop", "sigma": 2.5, "release": False}),
    ]
