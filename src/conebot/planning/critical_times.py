"""The critical times of a plan: the instants where its motion must be evaluated.

On a move q = q_from + s(t)·Δq with s(t) piecewise cubic, every extremum of a joint's position,
velocity, acceleration and jerk, and of anything affine in q (the link-4 pitch), lies at a law
breakpoint, where the velocity turns (the law's turning times) or where it crosses zero
(:func:`velocity_zeros`): :func:`sample_times` lists those instants. Used by
:func:`conebot.planning.verify.verify_plan`, which proves the singularity margin, not affine in
q, between them (:mod:`conebot.planning.margin_proof`).
"""

from __future__ import annotations

import math

import numpy as np

from conebot.trajectory.plan import Plan
from conebot.trajectory.profile import Profile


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
