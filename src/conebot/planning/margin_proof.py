"""The singularity margin of a plan, proven on every move, not only at its critical times.

The margin is not affine in q, so its extrema need not lie at the instants
:func:`~conebot.planning.critical_times.sample_times` lists: :func:`certified_margin` bounds it
between them by a Lipschitz argument in the move's path parameter s. Used by
:func:`conebot.planning.verify.verify_plan`.
"""

from __future__ import annotations

import numpy as np

from conebot.model.cell import Cell
from conebot.model.singularity import singularity_margin
from conebot.trajectory.plan import Plan
from conebot.trajectory.profile import evaluate

MARGIN_GRID = 33
"""Points of a move's s range where the singularity margin is sampled before refining."""


def certified_margin(cell: Cell, plan: Plan, t: np.ndarray, q: np.ndarray) -> tuple[float, bool]:
    """The smallest singularity margin [m] found, and whether the required one is proven on
    every move.

    On a move the margin is Lipschitz in s: it depends on q2 and q3 only (the TCP's radius
    from the base axis and the wrist's distance from the elbow circles), each at most
    (a2 + a3 + a4)·(|Δq2| + |Δq3|) per unit s. Each move's s range is sampled (33 points), and
    every interval whose Lipschitz lower bound falls below the requirement is halved until it
    is proven, a sample violates it, or it is narrower than 1e-12 (round-off) — all moves'
    intervals together, each with its own move's bound.
    """
    arm = cell.arm
    need = cell.singularity_margin_m - 1e-12
    best = float(np.min(singularity_margin(arm, q[:, :3])))  # the exact instants (dwells too)
    moves = [seg for seg in plan.segments if seg.move is not None]
    if best < need or not moves:
        return best, best >= need
    lever = arm.a2 + arm.a3 + arm.a4
    grids, q0, dq, lip = [], [], [], []
    for seg in moves:
        mv = seg.move
        assert mv is not None
        sel = (t >= seg.start_s) & (t <= seg.start_s + seg.duration_s)
        s_vals = evaluate(mv.profile, t[sel] - seg.start_s)[0]
        grids.append(np.linspace(float(np.min(s_vals)), float(np.max(s_vals)), MARGIN_GRID))
        q0.append(mv.q_from)
        dq.append(mv.delta)
        lip.append(lever * (abs(float(mv.delta[1])) + abs(float(mv.delta[2]))))
    Q0, DQ = np.array(q0)[:, :3], np.array(dq)[:, :3]

    def margin(sv: np.ndarray, k: np.ndarray) -> np.ndarray:
        out: np.ndarray = singularity_margin(arm, Q0[k] + sv[:, None] * DQ[k])
        return out

    sv = np.concatenate(grids)
    k = np.repeat(np.arange(len(moves)), MARGIN_GRID)
    mvals = margin(sv, k)
    inner = np.ones(sv.size, dtype=bool)  # an interval starts at every grid point but a last
    inner[MARGIN_GRID - 1 :: MARGIN_GRID] = False
    lo, hi, mlo, mhi = sv[inner], sv[1:][inner[:-1]], mvals[inner], mvals[1:][inner[:-1]]
    k = k[inner]
    L = np.array(lip)[k]
    best = min(best, float(np.min(mvals)))
    for _ in range(64):
        keep = ((mlo + mhi) / 2 - L * (hi - lo) / 2 < need) & (hi - lo > 1e-12)
        if not keep.any() or best < need:
            break
        lo, hi, mlo, mhi, k, L = lo[keep], hi[keep], mlo[keep], mhi[keep], k[keep], L[keep]
        mid = 0.5 * (lo + hi)
        mm = margin(mid, k)
        best = min(best, float(np.min(mm)))
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        mlo, mhi = np.concatenate([mlo, mm]), np.concatenate([mm, mhi])
        k, L = np.concatenate([k, k]), np.concatenate([L, L])
    return best, best >= need
