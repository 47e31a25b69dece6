"""The braking rate β, written once (conebot.planning.protective.braking_rate), checked against
its definition on the shipped cells' plans: β = (factor − 1)·a_s / sup|ṡ|, sup|ṡ| bracketed
from samples alone (tests.oracles.law_speed_bracket), and braking at β from full rate keeps
every joint within factor × its acceleration limit (issue 26)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot import load_cell, plan_order
from conebot.planning import Cell, Plan
from conebot.planning.protective import braking_rates
from conebot.safety.ssm import SsmMonitor, _move_params
from conebot.trajectory.profile import evaluate
from tests.oracles import law_speed_bracket

CELLS = ("compact", "counter", "default")
ORDERS = (("vanilla",), ("vanilla", "vanilla"), ("vanilla", "chocolate", "mango"))
REL = 1e-12  # a few ulps of the arithmetic


@pytest.fixture(scope="module")
def cases() -> list[tuple[str, Cell, Plan]]:
    out = []
    for name in CELLS:
        cell = load_cell(name)
        out += [(f"{name} {' '.join(o)}", cell, plan_order(o, cell)) for o in ORDERS]
    return out


def _a_s(cell: Cell, delta: np.ndarray) -> float:
    d = np.abs(delta)
    return float(np.min(np.asarray(cell.arm.limits.acceleration)[d > 0] / d[d > 0]))


def test_beta_is_its_definition_on_every_move(cases) -> None:  # type: ignore[no-untyped-def]
    for what, cell, plan in cases:
        f = cell.ssm.braking_factor
        beta = braking_rates(plan, cell, cell.ssm)
        for k, seg in enumerate(plan.segments):
            if seg.move is None:
                assert beta[k] == math.inf, what
                continue
            lo, hi = law_speed_bracket(seg.move.profile)
            top = (f - 1) * _a_s(cell, seg.move.delta)
            # sup|ṡ| ∈ [lo, hi], so the definition's β lies in [top/hi, top/lo]
            assert top / hi * (1 - REL) <= beta[k] <= top / lo * (1 + REL), f"{what}: seg {k}"


def test_braking_at_beta_from_full_rate_keeps_factor_times_the_limits(cases) -> None:  # type: ignore[no-untyped-def]
    for what, cell, plan in cases:
        acc = np.asarray(cell.arm.limits.acceleration)
        beta = braking_rates(plan, cell, cell.ssm)
        for k, seg in enumerate(plan.segments):
            if seg.move is None:
                continue
            pr, d = seg.move.profile, np.abs(seg.move.delta)
            t = np.linspace(0.0, pr.duration, 20_001)
            sd, sdd = (np.abs(x) for x in evaluate(pr, t)[1:3])
            assert np.all(d[:, None] * sdd <= acc[:, None] * (1 + 1e-9)), what  # the plan's
            # q̈ = Δq·(s̈·r² + ṡ·ṙ), r ≤ 1, |ṙ| = β
            qdd = d[:, None] * (sdd + sd * beta[k])[None, :]
            assert np.all(qdd <= cell.ssm.braking_factor * acc[:, None] * (1 + 1e-9)), what


def test_the_monitor_brakes_at_the_shared_rates(cases) -> None:  # type: ignore[no-untyped-def]
    """What the compiled tick reads: the shared β on moves, the next move's on a dwell."""
    for what, cell, plan in cases:
        beta = braking_rates(plan, cell, cell.ssm)
        assert np.array_equal(_move_params(plan, cell, cell.ssm)[2], beta), what
        packed = SsmMonitor(plan, cell)._args[6]  # PlanArrays.beta, as the kernels get it
        nxt = beta.copy()
        for i in range(len(nxt) - 2, -1, -1):
            if math.isinf(nxt[i]):
                nxt[i] = nxt[i + 1]
        assert np.array_equal(packed, nxt), what


def test_issue_26_numbers_on_compact_vanilla_vanilla(cases) -> None:  # type: ignore[no-untyped-def]
    """The monitor's 5.49700788 1/s is the definition's; the sweep's old 5.49702631 read ṡ at
    the law's breakpoints only and missed its peak inside a jerk piece."""
    ((_, cell, plan),) = [c for c in cases if c[0] == "compact vanilla vanilla"]
    seg = plan.segments[0]
    assert seg.move is not None
    beta = float(braking_rates(plan, cell, cell.ssm)[0])
    assert round(beta, 8) == 5.49700788
    top = (cell.ssm.braking_factor - 1) * _a_s(cell, seg.move.delta)
    knots = top / max(abs(v) for v in seg.move.profile.v)
    assert round(knots, 8) == 5.49702631
    lo, hi = law_speed_bracket(seg.move.profile)
    assert knots > top / lo  # outside the definition's bracket: not a valid β
    assert top / hi <= beta <= top / lo
