"""Where a plan's motion must be evaluated, and what a Lipschitz bound proves between.

On a move q = q_from + s(t)·Δq with s(t) piecewise cubic, every extremum of a joint's position,
velocity, acceleration and jerk, and of anything affine in q (the link-4 pitch), lies at a law
breakpoint, where the velocity turns or where it crosses zero: :func:`sample_times` lists those
instants. The singularity margin is not affine: :func:`certified_margin` proves it on every
move. Used by :func:`conebot.planning.verify.verify_plan`.
"""

from __future__ import annotations

import math

import numpy as np

from conebot.model.cell import Cell
from conebot.model.singularity import singularity_margin
from conebot.trajectory.plan import Plan
from conebot.trajectory.profile import Profile, evaluate

MARGIN_GRID = 33
"""Points of a move's s range where the singularity margin is sampled before refining."""


def velocity_zeros(prof: Profile) -> list[float]:
    """Instants inside pieces where the velocity crosses 0 (where the position turns) [s].

    On a piece ṡ(τ) = v0 + a0·τ + j·τ²/2: its roots in (0, dt), the smaller first.
    """
    t, v, a, j = prof.t, prof.v, prof.a, prof.j
    out: list[float] = []
    for k, jj in enumerate(j):
        t0 = t[k]
        dt = t[k + 1] - t0
        if dt <= 0.0:
            continue
        v0, a0 = v[k], a[k]
        if jj == 0.0:
            if a0 != 0.0:
                r = -v0 / a0
                if 0.0 < r < dt:
                    out.append(t0 + r)
            continue
        disc = a0 * a0 - 2.0 * jj * v0
        if disc >= 0.0:
            sq = math.sqrt(disc)
            r1, r2 = (-a0 - sq) / jj, (-a0 + sq) / jj
            if 0.0 < r1 < dt:
                out.append(t0 + r1)
            if 0.0 < r2 < dt:
                out.append(t0 + r2)
    return out


def sample_times(plan: Plan, dt: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Instants to check (right limits), and breakpoints and boundaries (both limits).

    On a move q = q_from + s(t)·Δq with s(t) piecewise cubic, every extremum of a joint's
    position, velocity, acceleration and jerk, and of the link-4 pitch (affine in s), lies at a
    law breakpoint (both limits), where the velocity turns (s̈ = 0 inside a piece) or where it
    crosses 0 (ṡ = 0 inside a piece): those instants are exact. A grid every ``dt`` is added
    only where no closed form exists (``dt`` given: the cone acceleration bound).
    """
    parts = [np.array([0.0])]
    edges = [np.array([0.0])]
    for seg in plan.segments:
        a, b = seg.start_s, seg.start_s + seg.duration_s
        edges.append(np.array([a, b]))
        if seg.move is None:  # Plan.evaluate holds q_from: its ends and middle show it
            parts.append(np.array([a, 0.5 * (a + b), b]))
            continue
        prof = seg.move.profile
        bp = np.clip(a + np.asarray(prof.t), a, b)
        inner = a + np.asarray([*prof.turning_times(), *velocity_zeros(prof)])
        parts += [bp, np.clip(inner, a, b), np.array([0.5 * (a + b)])]
        if dt is not None:
            parts.append(np.linspace(a, b, max(math.ceil(seg.duration_s / dt), 1) + 1))
        edges.append(bp)
    return np.unique(np.concatenate(parts)), np.unique(np.concatenate(edges))


def certified_margin(cell: Cell, plan: Plan, t: np.ndarray, q: np.ndarray
                      ) -> tuple[float, bool]:  # fmt: skip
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
