"""The verifier: it passes a good plan and rejects tampered ones."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conebot import InfeasibleError
from conebot.planning.cell import Cell
from conebot.planning.plan import Plan
from conebot.planning.planner import plan_order
from conebot.planning.verify import verify_plan


@pytest.fixture
def good(cell: Cell) -> Plan:
    return plan_order(["vanilla", "mango"], cell)


def _replace_move(plan: Plan, k: int, **changes: object) -> Plan:
    segs = list(plan.segments)
    idx = [i for i, s in enumerate(segs) if s.kind == "move"][k]
    segs[idx] = dataclasses.replace(segs[idx], **changes)  # type: ignore[arg-type]
    return dataclasses.replace(plan, segments=tuple(segs))


def test_verifier_passes_the_good_plan(good: Plan, cell: Cell) -> None:
    assert verify_plan(good, cell).ok


def test_verifier_catches_a_too_fast_move(good: Plan, cell: Cell) -> None:
    seg = good.moves[1]
    assert seg.move is not None
    fast = seg.move.slowed(0.9)  # 10 % faster: accelerations × 1/0.81
    bad = _replace_move(good, 1, move=fast)
    rep = verify_plan(bad, cell)
    assert not rep.ok and any("acceleration limit exceeded" in f for f in rep.failures)


def test_verifier_catches_a_tipping_cone(good: Plan, cell: Cell) -> None:
    seg = good.moves[0]
    assert seg.move is not None
    tipped_to = seg.q_to + np.array([0, 0, 0, 0.01])
    mv = dataclasses.replace(seg.move, q_to=tipped_to)
    rep = verify_plan(_replace_move(good, 0, move=mv, q_to=tipped_to), cell)
    assert not rep.ok
    assert any("cone tips" in f for f in rep.failures)
    assert any("q jumps" in f for f in rep.failures)


def test_verifier_catches_a_missed_station(good: Plan, cell: Cell) -> None:
    arrivals = list(good.arrivals)
    arrivals[2] = (arrivals[2][0], arrivals[2][1] + 1e-6)
    rep = verify_plan(dataclasses.replace(good, arrivals=tuple(arrivals)), cell)
    assert not rep.ok and any("arrival at vanilla misses" in f for f in rep.failures)


def test_verifier_catches_jerk_and_cone_violations(compact: Cell) -> None:
    with pytest.raises(InfeasibleError, match=r"fails verification: .*jerk") as info:
        plan_order(["mango"], compact, law="bang-bang")
    rep = info.value.report  # the refused plan's report travels with the error
    assert not rep.ok
    assert any("jerk limit exceeded" in f for f in rep.failures)
    # remove the cone slow-down: the bound is broken
    fast = plan_order(["mango"], dataclasses.replace(compact, cone_accel_max_mps2=None))
    rep2 = verify_plan(fast, compact)
    assert any("cone acceleration" in f for f in rep2.failures)


def test_verifier_catches_singularity_and_cycle_time(good: Plan, cell: Cell) -> None:
    strict = dataclasses.replace(cell, singularity_margin_m=1.0, max_cycle_s=10.0)
    rep = verify_plan(good, strict)
    assert any("singularity margin" in f for f in rep.failures)
    assert any("cycle time" in f for f in rep.failures)
