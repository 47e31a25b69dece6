"""Rendering speed: the order-cycle animation to GIF (issue 6: a 60 s cycle at 20 fps < 60 s)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from conebot.config import default_cell
from conebot.planning import plan_order


def bench_viz(quick: bool) -> list[dict[str, object]]:
    from conebot.viz.animate import animate_cycle

    cell = default_cell()
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    fps = 20.0
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        _, frames = animate_cycle(
            plan, cell, Path(d) / "c.gif", fps=fps, speed=4.0 if quick else 1.0
        )
        dt = time.perf_counter() - t0
    per_frame = dt / frames
    return [
        {
            "name": f"GIF, {plan.cycle_time_s:.1f} s cycle at 20 fps: {frames} frames, per frame",
            "conebot_s": per_frame,
            "baseline_s": None,
            "baseline": "",
        },
        {
            "name": "GIF, a 60 s cycle at 20 fps (1200 frames), projected",
            "conebot_s": per_frame * 1200,
            "baseline_s": None,
            "baseline": "target 60 s",
        },
    ]
