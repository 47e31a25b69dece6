"""certified_margin (all moves' intervals refined together) against the per-move refinement
it replaced (frozen below, as it was at d576d19): the same margin to the bit and the same
verdict on every shipped plan, and on plans whose requirement is raised until they fail."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.model.cell import Cell
from conebot.model.singularity import singularity_margin
from conebot.planning import all_orders, plan_order
from conebot.planning.critical_times import sample_times
from conebot.planning.margin_proof import MARGIN_GRID, certified_margin
from conebot.trajectory.plan import Plan
from conebot.trajectory.profile import evaluate


def frozen_margin(cell: Cell, plan: Plan, t: np.ndarray, q: np.ndarray) -> tuple[float, bool]:
    arm = cell.arm
    need = cell.singularity_margin_m - 1e-12
    best = float(np.min(singularity_margin(arm, q[:, :3])))
    ok = best >= need
    lever = arm.a2 + arm.a3 + arm.a4
    for seg in plan.segments:
        mv = seg.move
        if mv is None or not ok:
            continue
        sel = (t >= seg.start_s) & (t <= seg.start_s + seg.duration_s)
        s_vals = evaluate(mv.profile, t[sel] - seg.start_s)[0]
        s_lo, s_hi = float(np.min(s_vals)), float(np.max(s_vals))
        d = mv.delta
        L = lever * (abs(float(d[1])) + abs(float(d[2])))

        def margin(sv: np.ndarray, mv=mv) -> np.ndarray:  # type: ignore[no-untyped-def]
            return singularity_margin(arm, (mv.q_from + sv[:, None] * mv.delta)[:, :3])

        sv = np.linspace(s_lo, s_hi, MARGIN_GRID)
        mvals = margin(sv)
        lo, hi, mlo, mhi = sv[:-1], sv[1:], mvals[:-1], mvals[1:]
        best = min(best, float(np.min(mvals)))
        for _ in range(64):
            keep = ((mlo + mhi) / 2 - L * (hi - lo) / 2 < need) & (hi - lo > 1e-12)
            if not keep.any() or best < need:
                break
            lo, hi, mlo, mhi = lo[keep], hi[keep], mlo[keep], mhi[keep]
            mid = 0.5 * (lo + hi)
            mm = margin(mid)
            best = min(best, float(np.min(mm)))
            lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
            mlo, mhi = np.concatenate([mlo, mm]), np.concatenate([mm, mhi])
        ok = best >= need
    return best, ok


@functools.cache
def cases() -> list[tuple[Cell, Plan]]:
    out = []
    for name, step in (("default", 3), ("compact", 3), ("counter", 13)):
        cell = load_cell(name)
        out += [(cell, plan_order(o, cell)) for o in all_orders(cell)[::step]]
    return out


def test_passing_plans_give_the_same_margin_to_the_bit() -> None:
    for cell, plan in cases():
        t = sample_times(plan, None)[0]
        q = plan.evaluate(t)[0]
        new, old = certified_margin(cell, plan, t, q), frozen_margin(cell, plan, t, q)
        assert new == old and new[1]


@pytest.mark.parametrize("over", [0.9, 0.999, 1.0, 1.001])
def test_a_requirement_near_the_true_minimum_gives_the_same_verdict(over: float) -> None:
    """Raised to just below / at / above the smallest margin found: the verdicts agree; where
    both fail the new one may have refined other moves too, so its minimum is ≤ the old."""
    for cell, plan in cases()[::4]:
        t = sample_times(plan, None)[0]
        q = plan.evaluate(t)[0]
        m = certified_margin(cell, plan, t, q)[0]
        raised = replace(cell, singularity_margin_m=m * over)
        new, old = certified_margin(raised, plan, t, q), frozen_margin(raised, plan, t, q)
        assert new[1] == old[1] == (over <= 1.0)
        assert new[0] == old[0] if new[1] else new[0] <= old[0]
