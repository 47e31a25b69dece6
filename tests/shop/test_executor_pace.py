"""The executor's clock: after a stall it does not run more than MAX_TICKS_PER_WAKE of backlog
(against people data from one instant), and it logs every step of the cycle."""

from __future__ import annotations

import types
from typing import Any

import pytest

import conebot.shop.executor as ex_mod
from conebot.config import load_cell
from conebot.planning import plan_order

ORDER = ("vanilla", "chocolate", "mango")


class _Store:
    def __init__(self) -> None:
        self.steps: list[str] = []

    def transition(self, oid: int, frm: Any, to: str, now: float, **kw: Any) -> bool:
        if to == "preparing" and kw.get("step"):
            self.steps.append(kw["step"])
        return True

    def log(self, *a: Any, **k: Any) -> int:
        return 0

    def setting(self, k: str, d: Any) -> Any:
        return d


class _Feed:
    def latest(self) -> None:
        return None

    def stale(self, now: float) -> bool:
        return False


def test_a_stall_runs_at_most_the_backlog_cap_and_every_step_is_logged(
        monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    cell = load_cell("compact")
    plan = plan_order(ORDER, cell)
    planner = types.SimpleNamespace(plan=lambda flavors: plan)
    store = _Store()
    ex = ex_mod.Executor(store, cell, _Feed(), planner, speed=1.0)  # type: ignore[arg-type]
    clock = {"now": 0.0, "stalled": False}
    sleeps: list[tuple[float, float]] = []  # (cycle time reached, sleep asked)

    def sleep(s: float) -> None:
        reached = ex._tick.get("t_s", 0.0)
        sleeps.append((reached, s))
        if not clock["stalled"] and reached >= 1.0:
            clock["now"] += 15.0  # the wall clock jumps 15 s: the process was stalled
            clock["stalled"] = True
        clock["now"] += max(s, 1e-6)

    fake = types.SimpleNamespace(monotonic=lambda: clock["now"], sleep=sleep, time=lambda: 0.0)
    monkeypatch.setattr(ex_mod, "time", fake)
    order = types.SimpleNamespace(id=1, flavors=ORDER)
    ex._serve(order)  # type: ignore[arg-type]
    i = next(k for k, (t, _) in enumerate(sleeps) if t >= 1.0)  # the stall happens in sleep i
    j = next(k for k in range(i + 1, len(sleeps)) if sleeps[k][1] > 0)  # the next real sleep
    caught_up = sleeps[j][0] - sleeps[i][0]
    cap = ex_mod.MAX_TICKS_PER_WAKE * cell.ssm.tick_s
    assert cap - 0.1 <= caught_up <= cap + 2 * cell.ssm.tick_s  # 10 s of the 15 s backlog
    assert store.steps == ["planning", "cone", "flavor 1: vanilla", "flavor 2: chocolate",
                           "flavor 3: mango", "handing over"]  # fmt: skip
