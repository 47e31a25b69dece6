"""Serve an order: plan it on the paper's cell; the plan comes back verified.

Run: python examples/03_order.py
"""

import dataclasses

import conebot

cell = conebot.load_cell("default")
plan = conebot.plan_order(["vanilla", "chocolate", "mango"], cell)  # flavor 1 at the bottom
for seg in plan.segments:
    print(f"{seg.start_s:7.3f} s  {seg.kind:5s}  {seg.label}")
print(f"cycle {plan.cycle_time_s:.3f} s; verified: {plan.verification.ok}")

t, q, qd, qdd = plan.sample(0.01)  # (T,), (T, 4) each: ready for a controller
print("samples:", len(t))

hurried = dataclasses.replace(cell, max_cycle_s=20.0)
try:
    conebot.plan_order(["vanilla"], hurried)
except conebot.InfeasibleError as exc:
    print("refused:", exc)
