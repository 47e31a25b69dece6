"""Records cycle_times.json: every order's cycle time and verifier figures on the shipped cells.

Recorded at 61f7c26 (before issue 25's planning speed work), from this repository's root::

    git archive 61f7c26 src | tar -x -C /tmp/before-25
    PYTHONPATH=/tmp/before-25/src python tests/planning/data/record_cycle_times.py

tests/planning/test_speed_equivalence.py holds today's planner to it: no order slower, the
verifier's figures the same to a stated tolerance (the file was made on one CPU; see there).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from conebot import load_cell, plan_order
from conebot.planning.planner import all_orders

FIELDS = (
    "min_singularity_margin_m",
    "max_cone_accel_mps2",
    "min_clearance_m",
    "max_velocity_ratio",
    "max_acceleration_ratio",
)


def main() -> None:
    out: dict[str, list[dict[str, object]]] = {}
    for name in ("default", "compact", "counter"):
        cell = load_cell(name)
        rows = []
        for order in all_orders(cell):
            plan = plan_order(order, cell)
            rep = plan.verification
            assert rep is not None
            fig = {f: getattr(rep, f) for f in FIELDS}
            rows.append(
                {
                    "order": list(order),
                    "cycle_time_s": plan.cycle_time_s,
                    "moves": sum(1 for s in plan.segments if s.kind == "move"),
                    **{
                        k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                        for k, v in fig.items()
                    },
                }
            )
        out[name] = rows
    path = Path(__file__).with_name("cycle_times.json")
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
