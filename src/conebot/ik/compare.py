"""Side-by-side comparison of the IK methods on random targets (``conebot ik-compare``).

Every method is judged by the same FK-verified criterion: a target counts as solved when the
returned configuration puts the TCP within :data:`SUCCESS_TOL_M` of the target with link 4
within :data:`SUCCESS_TOL_M` rad of level. Reachable targets are FK images of random level
configurations; unreachable ones are random points whose exact distance to the workspace is
positive (:func:`conebot.ik.closed_form.workspace_excess`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from conebot.errors import UnreachableError
from conebot.ik.closed_form import ik, workspace_excess
from conebot.ik.closed_form_batch import ik_batch
from conebot.ik.numeric import ik_numeric, ik_numeric_batch
from conebot.model.arm import Arm
from conebot.model.kinematics import level_configuration, tcp_position, wrap_angle

SUCCESS_TOL_M = 1e-10
"""Success: the TCP within this of the target [m], link 4 within this of level [rad]."""
PAPER_MAX_TARGETS = 1000
"""The paper's method is slow (a pinv per step): it runs on at most this many targets."""
PAPER_MAX_UNREACHABLE = 20
"""On unreachable targets its loop runs until its stall counter fires (thousands of steps):
it is tried on at most this many."""
LM_MAX_UNREACHABLE = 1000

T = TypeVar("T")
Progress = Callable[[Iterable[T], int, str], Iterator[T]]


def _no_progress(it: Iterable[T], total: int, desc: str) -> Iterator[T]:
    return iter(it)


@dataclass(frozen=True, slots=True)
class MethodStats:
    """Statistics of one method over the reachable and unreachable target sets.

    Attributes:
        method: Method name.
        targets: Number of reachable targets tried.
        success_rate: Fraction solved (FK-verified, ≤ 1e-10 m and rad).
        max_error_m: Largest FK position error over the targets [m] (best solution).
        median_error_m: Median FK position error [m].
        median_time_s: Median wall time per target [s] (batched: total / N).
        median_iterations: Median iterations (0 for the closed form).
        max_iterations: Largest iteration count.
        rejection_rate: Fraction of unreachable targets correctly *not* reported solved.
        unreachable_targets: Number of unreachable targets tried.
    """

    method: str
    targets: int
    success_rate: float
    max_error_m: float
    median_error_m: float
    median_time_s: float
    median_iterations: float
    max_iterations: int
    rejection_rate: float
    unreachable_targets: int


def sample_targets(arm: Arm, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n reachable targets (FK of random level configurations) and n unreachable ones [m]."""
    q = wrap_angle(level_configuration(arm, rng.uniform(-math.pi, math.pi, (n, 3))))
    reach = tcp_position(arm, q)
    span = arm.d1 + arm.a2 + arm.a3 + arm.a4
    out: list[np.ndarray] = []
    while sum(len(o) for o in out) < n:
        P = rng.uniform(-2 * span, 2 * span, (4 * n, 3))
        out.append(P[workspace_excess(arm, P) > 1e-6])
    return reach, np.concatenate(out)[:n]


def _stats(
    name: str,
    err: np.ndarray,
    pitch: np.ndarray,
    times: np.ndarray,
    iters: np.ndarray,
    rejected: np.ndarray,
) -> MethodStats:
    ok = (err <= SUCCESS_TOL_M) & (pitch <= SUCCESS_TOL_M)
    return MethodStats(
        method=name,
        targets=len(err),
        success_rate=float(ok.mean()),
        max_error_m=float(np.max(err)),
        median_error_m=float(np.median(err)),
        median_time_s=float(np.median(times)),
        median_iterations=float(np.median(iters)),
        max_iterations=int(np.max(iters)),
        rejection_rate=float(rejected.mean()),
        unreachable_targets=len(rejected),
    )


def compare_ik(
    arm: Arm, n: int = 10_000, seed: int = 0, progress: Progress[np.ndarray] = _no_progress
) -> list[MethodStats]:
    """Run every method on the same n reachable and n unreachable targets.

    Args:
        arm: The arm.
        n: Number of targets of each kind.
        seed: Seed for the targets.
        progress: Wraps per-target loops (e.g. a tqdm progress bar); called as
            ``progress(iterable, total, description)``.
    """
    rng = np.random.default_rng(seed)
    P, U = sample_targets(arm, n, rng)
    q0 = np.zeros(4)
    rows = []

    # closed form, one call per target: best (smallest-error) solution
    err, pitch, times = np.empty(n), np.empty(n), np.empty(n)
    for k, p in enumerate(progress(P, n, "closed form")):
        t0 = time.perf_counter()
        sols = ik(arm, p)
        times[k] = time.perf_counter() - t0
        best = min(sols, key=lambda s: s.position_error_m)
        err[k], pitch[k] = best.position_error_m, best.pitch_error_rad
    rej = np.empty(len(U), dtype=bool)
    for k, u in enumerate(U):
        try:
            ik(arm, u)
            rej[k] = False
        except UnreachableError:
            rej[k] = True
    rows.append(_stats("closed-form", err, pitch, times, np.zeros(n), rej))

    # closed form, batched
    t0 = time.perf_counter()
    b = ik_batch(arm, P)
    dt = (time.perf_counter() - t0) / n
    k_best = np.nanargmin(np.where(b.valid, b.position_error_m, np.inf), axis=1)
    rows_idx = np.arange(n)
    rows.append(
        _stats(
            "closed-form batched",
            b.position_error_m[rows_idx, k_best],
            b.pitch_error_rad[rows_idx, k_best],
            np.full(n, dt),
            np.zeros(n),
            np.asarray(~ik_batch(arm, U).valid.any(axis=1)),
        )
    )

    # LM, one call per target, from home
    iters = np.empty(n)
    for k, p in enumerate(progress(P, n, "lm")):
        s = ik_numeric(arm, p, q0)
        err[k], pitch[k], times[k], iters[k] = (
            s.position_error_m,
            s.pitch_error_rad,
            s.time_s,
            s.iterations,
        )
    rej = np.array(
        [not ik_numeric(arm, u, q0, max_searches=3).converged for u in U[:LM_MAX_UNREACHABLE]]
    )
    rows.append(_stats("lm", err, pitch, times, iters, rej))

    # LM, batched
    t0 = time.perf_counter()
    nb = ik_numeric_batch(arm, P, q0)
    dt = (time.perf_counter() - t0) / n
    conv_u = ik_numeric_batch(arm, U, q0, max_searches=3).converged
    rows.append(
        _stats(
            "lm batched",
            nb.position_error_m,
            nb.pitch_error_rad,
            np.full(n, dt),
            nb.iterations,
            ~conv_u,
        )
    )

    # the paper's method
    m = min(n, PAPER_MAX_TARGETS)
    err_p, pitch_p, times_p, it_p = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for k, p in enumerate(progress(P[:m], m, "paper")):
        s = ik_numeric(arm, p, q0, method="paper")
        err_p[k], pitch_p[k], times_p[k], it_p[k] = (
            s.position_error_m,
            s.pitch_error_rad,
            s.time_s,
            s.iterations,
        )
    rej_p = np.array(
        [
            ik_numeric(arm, u, q0, method="paper").position_error_m > SUCCESS_TOL_M
            for u in U[:PAPER_MAX_UNREACHABLE]
        ]
    )
    rows.append(_stats("paper", err_p, pitch_p, times_p, it_p, rej_p))
    return rows
