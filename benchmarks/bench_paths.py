"""Safe paths: the time-optimal law along a path, detours, and the cycles they give.

Rows (times): the shaped law for one compact move vs the uniform slow-down it replaces (both
include finding the peak cone acceleration), toppra's acceleration-level solve of the same
move, and planning a 3-flavor order on the counter cell (detours) vs the compact one (none).
Also printed: the compact cycle under the uniform slow-down, the shaped laws, and toppra's
acceleration-only lower bound — the numbers docs/planning.md quotes.
"""

from __future__ import annotations

import math

from timing import best  # type: ignore[import-not-found]

from conebot.config import load_cell
from conebot.planning import plan_order
from conebot.planning.legs import max_cone_accel, path_accel, shaped_law
from conebot.trajectory import plan_move
from conebot.trajectory.move import path_bounds
from conebot.trajectory.topp import toppra_law, toppra_lower_bound


def cycle_table() -> dict[str, float]:
    """The compact 3-flavor cycle three ways [s]."""
    cell = load_cell("compact")
    A = cell.cone_accel_max_mps2
    assert A is not None
    plan = plan_order(("vanilla", "chocolate", "mango"), cell)
    dwell = sum(s.duration_s for s in plan.segments if s.kind == "dwell")
    uniform = lower = 0.0
    for seg in plan.moves:
        mv = plan_move(seg.q_from, seg.q_to, cell.arm.limits, "jerk")
        uniform += mv.duration * max(1.0, math.sqrt(max_cone_accel(cell, mv) / A))
        b, c = path_accel(cell, mv)
        v, a, _ = path_bounds(mv.delta, cell.arm.limits)
        lower += toppra_lower_bound(b, c, A, v, a)
    return {"shaped": plan.cycle_time_s, "uniform": dwell + uniform, "lower": dwell + lower}


def bench_paths(quick: bool) -> list[dict[str, object]]:
    compact, counter = load_cell("compact"), load_cell("counter")
    order = ("vanilla", "chocolate", "mango")
    first = plan_order(order, compact).moves[0]
    mv = plan_move(first.q_from, first.q_to, compact.arm.limits, "jerk")
    A = compact.cone_accel_max_mps2
    assert A is not None
    b, c = path_accel(compact, mv)
    v, a, _ = path_bounds(mv.delta, compact.arm.limits)
    n = 3 if quick else 10

    def uniform() -> object:
        return mv.slowed(math.sqrt(max_cone_accel(compact, mv) / A))

    rows: list[dict[str, object]] = [
        {
            "name": "shaped law, one compact move (+ peak check)",
            "conebot_s": best(lambda: shaped_law(compact, mv), n, 3),
            "baseline_s": best(uniform, n, 3),
            "baseline": "uniform slow-down (+ peak search)",
        },
        {
            "name": "toppra_law, same move (no jerk bound)",
            "conebot_s": best(lambda: toppra_law(b, c, A, v, a), 2 if quick else 5, 3),
            "baseline_s": None,
            "baseline": "toppra 0.6, 256 intervals, 96 faces",
        },
        {
            "name": "plan_order + verify, counter, 3 flavors",
            "conebot_s": best(lambda: plan_order(order, counter), 1, 2 if quick else 3),
            "baseline_s": best(lambda: plan_order(order, compact), 1, 2 if quick else 3),
            "baseline": "the same on compact (no fixture in the way)",
        },
    ]
    cycles = cycle_table()
    print(
        "compact vanilla-chocolate-mango cycle: "
        f"shaped {cycles['shaped']:.3f} s, uniform slow-down {cycles['uniform']:.3f} s, "
        f"toppra acceleration-only lower bound {cycles['lower']:.3f} s"
    )
    return rows
