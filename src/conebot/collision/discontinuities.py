"""Where a plan's configuration jumps, and how far that moves each pair's distance.

A plan from the planner is continuous; a hand-built or tampered one need not be (a move of
zero duration or cut short, a segment that does not start where the last one ended, a law
whose pieces do not join). The contact check's screen bounds a distance between two samples
from both of them, which across a jump holds only from one side: each jump's size is added
to the bracket's travel (:func:`jump_travel`), so the screen stays exact there too.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.pairs import Pair
from conebot.collision.speeds import pair_speed_bounds
from conebot.model.cell import Cell
from conebot.trajectory.plan import Plan


def jump_travel(cell: Cell, plan: Plan, pairs: Sequence[Pair], ends: FloatArray) -> FloatArray:
    """How far each pair's distance can jump inside each bracket, (len(ends) − 1, P) [m].

    q can jump only where the plan's evaluation switches segment or law piece (its segment
    starts and :attr:`~conebot.trajectory.plan.Plan.breakpoints`); there the right- and
    left-hand limits of q differ by Δq, and a pair's distance by at most
    :func:`~conebot.collision.speeds.pair_speed_bounds` with |Δq| for the joint speeds (the
    straight joint-space path between the two, taken in unit time). A jump belongs to the
    bracket (t_l, t_r] that holds it: at t_r the sample is the right-hand limit while the
    samples before it lie on the left-hand side; at t_l every sample is on one side.

    Args:
        cell: The cell.
        plan: The plan.
        pairs: The pairs (P of them).
        ends: Bracket end times, increasing (B + 1,) [s].

    Returns:
        The summed jump bounds per bracket and pair (B, P) [m]; 0 where q is continuous.
    """
    out = np.zeros((max(len(ends) - 1, 0), len(pairs)))
    if not plan.segments or not out.size:
        return out
    t = np.unique(np.concatenate([plan.breakpoints, [s.start_s for s in plan.segments]]))
    dq = np.abs(plan.positions(t) - plan.positions(t, side="left"))
    at = np.searchsorted(ends, t, side="left") - 1
    hit = (at >= 0) & (at < len(out)) & dq.any(axis=1)
    np.add.at(out, at[hit], pair_speed_bounds(cell, plan, pairs, dq[hit]))
    return out
