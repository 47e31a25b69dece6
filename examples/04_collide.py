"""Collisions: the continuous-time contact check of a plan against a moving sphere.

Run: python examples/04_collide.py
"""

import conebot

cell = conebot.load_cell("default")
plan = conebot.plan_order(["mango"], cell)
# a person's head crossing the cell at 0.2 m/s, 1.6 m up
person = conebot.constant_velocity("person", [-1, 0, 1.6], [1, 0, 1.6], 0.3, 5.0, 15.0)
report = conebot.check_collisions(plan, cell, [person])
print("collision-free:", report.collision_free)
for c in report.intervals:
    print(
        f"  {c.start_s:.4f}–{c.end_s:.4f} s  {c.link} ↔ {c.obstacle}, "
        f"deepest {c.min_distance_m:.3f} m"
    )
