"""Speed-and-separation monitoring (ISO/TS 15066): the plan re-timed around a person.

Run: python examples/05_ssm.py
"""

import conebot

cell = conebot.load_cell("compact")
plan = conebot.plan_order(["vanilla"], cell)
walker = conebot.constant_velocity("walker", [0.45, -3, 0.35], [0.45, 3, 0.35], 0.15, 0.0, 3.75)
safe = conebot.monitor_plan(plan, cell, [walker])
print(f"planned {plan.cycle_time_s:.3f} s, monitored {safe.cycle_time_s:.3f} s")
for e in safe.events:
    print(
        f"  {e.t_s:7.3f} s {e.kind:10s} separation {e.separation_m:.3f} m, "
        f"S_p {e.protective_distance_m:.3f} m"
    )
