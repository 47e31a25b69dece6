"""Dynamics benchmarks: batched RNEA per state against pinocchio's RNEA per call, and a whole
simulated cycle against real time. Repeats are interleaved; medians with their spread."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from conebot.config import load_cell
from conebot.dynamics import inverse_dynamics
from conebot.planning import plan_order


def _interleaved(fs: list[Callable[[], object]], repeat: int) -> list[tuple[float, float]]:
    """(median, max − min) seconds of each function, its repeats interleaved with the others'."""
    times: list[list[float]] = [[] for _ in fs]
    for _ in range(repeat):
        for k, f in enumerate(fs):
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
    return [(statistics.median(t), max(t) - min(t)) for t in times]


def bench_dynamics(quick: bool) -> list[dict[str, object]]:
    import pinocchio as pin
    from oracles import pin_from_urdf  # type: ignore[import-not-found]

    cell = load_cell("compact")
    arm = cell.arm
    n = 10_000 if quick else 100_000
    n_pin = 2_000
    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.uniform(-2, 2, (n, 4)) for _ in range(3))
    model = pin_from_urdf(arm, 0.2)
    data = model.createData()

    def ours() -> None:
        inverse_dynamics(arm, q, qd, qdd, 0.2)

    def theirs() -> None:
        for k in range(n_pin):
            pin.rnea(model, data, q[k], qd[k], qdd[k])

    repeat = 5 if quick else 11
    (t_ours, s_ours), (t_pin, s_pin) = _interleaved([ours, theirs], repeat)
    rows: list[dict[str, object]] = [
        {
            "name": f"RNEA per state, batch of {n} (spread ±{s_ours / n * 1e9 / 2:.0f} ns)",
            "conebot_s": t_ours / n,
            "baseline_s": t_pin / n_pin,
            "baseline": f"pinocchio rnea per call (spread ±{s_pin / n_pin * 1e9 / 2:.0f} ns)",
        },
    ]
    from conebot.sim import simulate

    plan = plan_order(("vanilla", "chocolate", "mango"), cell)
    walls = [simulate(plan, cell, "ff").wall_s for _ in range(2 if quick else 5)]
    rows.append(
        {
            "name": f"simulate compact 3 flavors, {plan.cycle_time_s:.1f} s cycle "
            f"(spread {max(walls) - min(walls):.2f} s)",
            "conebot_s": statistics.median(walls),
            "baseline_s": plan.cycle_time_s,
            "baseline": "real time (goal ratio ≤ 1/20)",
        }
    )
    return rows
