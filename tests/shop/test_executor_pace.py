"""The executor on a driver: every step of the cycle is logged in order, the arm reported is
the driver's measured one, and after a host stall the arm is never driven in a burst."""

from __future__ import annotations

import types
from typing import Any

import numpy as np

from conebot.config import load_cell
from conebot.planning import plan_order
from conebot.robot import IdealDriver, ManualClock
from conebot.shop.executor import Executor

ORDER = ("vanilla", "chocolate", "mango")


class _Store:
    def __init__(self) -> None:
        self.steps: list[str] = []
        self.statuses: list[str] = []
        self.logs: list[tuple[str, dict[str, Any]]] = []

    def transition(self, oid: int, frm: Any, to: str, now: float, **kw: Any) -> bool:
        self.statuses.append(to)
        if to == "preparing" and kw.get("step"):
            self.steps.append(kw["step"])
        return True

    def log(self, kind: str, now: float, oid: Any = None, **k: Any) -> int:
        self.logs.append((kind, k))
        return 0

    def setting(self, k: str, d: Any) -> Any:
        return d

    def put_setting(self, *a: Any) -> None:
        pass


class _Feed:
    def latest(self) -> None:
        return None

    def stale(self, now: float) -> bool:
        return False


class _Stalling(ManualClock):
    """The host stalls 15 s once, 1 s into the cycle."""

    def __init__(self) -> None:
        super().__init__()
        self.stalled = False

    def sleep_until(self, t: float) -> None:
        super().sleep_until(t)
        if not self.stalled and t >= 1.0:
            self.stalled = True
            self.advance(15.0)


class _Recording(IdealDriver):
    def __init__(self, *a: Any, **k: Any) -> None:
        super().__init__(*a, **k)
        self.sent: list[np.ndarray] = []

    def _command(self, q: np.ndarray, qd_ff: np.ndarray) -> None:
        self.sent.append(q.copy())
        super()._command(q, qd_ff)


def test_every_step_is_logged_and_a_stall_drives_no_burst() -> None:
    cell = load_cell("compact")
    plan = plan_order(ORDER, cell)
    clock = _Stalling()
    driver = _Recording(cell, clock=clock)
    store = _Store()
    planner = types.SimpleNamespace(plan_from=lambda flavors, q: plan, law=None)
    ex = Executor(store, cell, _Feed(), planner, driver, clock)  # type: ignore[arg-type]
    ex.connect()
    ex._serve(types.SimpleNamespace(id=1, flavors=ORDER))  # type: ignore[arg-type]
    assert clock.stalled
    assert store.steps == [
        "planning",
        "cone",
        "flavor 1: vanilla",
        "flavor 2: chocolate",
        "flavor 3: mango",
        "handing over",
    ]
    assert store.statuses[-1] == "ready" and ex.state == "idle"
    late = [k for kind, k in store.logs if kind == "arm" and k.get("event") == "late"]
    assert len(late) == 1 and abs(late[0]["late_s"] - 15.0) < 0.02
    # one period of plan per command, stall or not: never faster than the joints' limits
    step = np.abs(np.diff(np.array(driver.sent), axis=0)) * cell.driver.rate_hz
    assert np.all(step <= np.array(cell.arm.limits.velocity) + 1e-9)
    snap = ex.snapshot()  # the arm as measured: home, where the cycle ended
    np.testing.assert_allclose(snap["q_rad"], plan.arrivals[-1][1], atol=1e-12)
    assert snap["q_cmd_rad"] == snap["q_rad"] and snap["driver"] == "ideal"


def test_with_no_verified_recovery_the_shop_stays_stopped_and_says_why() -> None:
    import dataclasses

    from conebot.model.kinematics import fk

    base = load_cell("compact")
    tcp = fk(base.arm, base.station("home").q)[:3, 3]  # a box where the cone is at home
    box = dataclasses.replace(
        base.geometry.boxes[0], name="crate", center=tcp, half=np.array([0.03, 0.03, 0.03])
    )
    cell = dataclasses.replace(
        base, geometry=dataclasses.replace(base.geometry, boxes=(*base.geometry.boxes, box))
    )
    clock = ManualClock()
    driver = IdealDriver(cell, clock=clock, q0=cell.station("customer").q)
    store = _Store()
    ex = Executor(store, cell, _Feed(), types.SimpleNamespace(), driver, clock)  # type: ignore[arg-type]
    ex.connect()  # the arm is at the customer, not home: a recovery is due
    assert ex._recover is not None
    ex._run_recovery()
    assert ex.state == "stopped" and "crate" in ex.why and "no verified recovery" in ex.why
    assert ex.snapshot()["recovery_error"] == ex.why
    np.testing.assert_array_equal(driver.read().q, cell.station("customer").q)  # unmoved
    assert any(k == "arm" and f.get("event") == "no recovery" for k, f in store.logs)
