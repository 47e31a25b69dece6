"""Planning benchmarks: a whole order planned and verified; rest-to-rest profiles vs ruckig."""

from __future__ import annotations

import math
from collections.abc import Callable

from timing import best, interleaved  # type: ignore[import-not-found]

import conebot.trajectory as tr
from conebot.config import default_cell, load_cell
from conebot.planning import plan_order, verify_plan


def bench_planning(quick: bool) -> list[dict[str, object]]:
    from ruckig import InputParameter, Ruckig, Trajectory

    cell = default_cell()
    order = ("vanilla", "chocolate", "mango")

    n = 3 if quick else 10
    t_plan = best(lambda: plan_order(order, cell), n, 3)  # always verified
    plan = plan_order(order, cell)
    t_verify = best(lambda: verify_plan(plan, cell), n, 3)
    compact = load_cell("compact")
    t_compact = best(lambda: plan_order(order, compact), 1, 2 if quick else 3)

    inp = InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [math.pi / 2]
    traj = Trajectory(1)
    otg = Ruckig(1)

    def ruckig_calc(v: float, a: float, j: float) -> None:
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
        otg.calculate(inp, traj)

    a = math.radians(20)
    calls = 2000 if quick else 20000
    rows: list[dict[str, object]] = [
        {
            "name": "plan_order (verified, 1 kHz), default, 3 flavors",
            "conebot_s": t_plan,
            "baseline_s": None,
            "baseline": "target 20 ms",
        },
        {
            "name": "verify_plan alone, default, 3 flavors",
            "conebot_s": t_verify,
            "baseline_s": None,
            "baseline": "",
        },
        {
            "name": "plan_order + verify, compact (cone bound, DP)",
            "conebot_s": t_compact,
            "baseline_s": None,
            "baseline": "",
        },
        {
            "name": "bang-bang profile per call",
            "conebot_s": best(lambda: tr.bang_bang(math.pi / 2, a), calls),
            "baseline_s": best(lambda: ruckig_calc(math.inf, a, math.inf), calls),
            "baseline": "ruckig calculate, max_jerk=inf",
        },
        {
            "name": "trapezoid profile per call",
            "conebot_s": best(lambda: tr.trapezoid(math.pi / 2, 0.5, a), calls),
            "baseline_s": best(lambda: ruckig_calc(0.5, a, math.inf), calls),
            "baseline": "ruckig calculate, max_jerk=inf",
        },
    ]

    def many(f: Callable[[], object], k: int = 1000) -> tuple[Callable[[], None], int]:
        def run() -> None:
            for _ in range(k):
                f()

        return run, k

    m = interleaved(
        {
            "ours": many(lambda: tr.jerk_limited(math.pi / 2, 0.5, a, 1.0)),
            "ruckig": many(lambda: ruckig_calc(0.5, a, 1.0)),
        },
        repeat=5 if quick else 21,
    )
    rows.append(
        {
            "name": "jerk-limited profile per call (closed form)",
            "conebot_s": m["ours"][0],
            "baseline_s": m["ruckig"][0],
            "baseline": "ruckig calculate",
            "spread": f"±{m['ours'][1] / 2:.0%} / ±{m['ruckig'][1] / 2:.0%}",
        }
    )
    return rows
