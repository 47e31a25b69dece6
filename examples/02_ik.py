"""Inverse kinematics of the level cone: every closed-form branch, and LM, FK-verified.

Run: python examples/02_ik.py
"""

import conebot

arm = conebot.seed_arm()
target = [0.5, 0.2, 1.3]
for s in conebot.ik(arm, target):  # up to four branches
    print(f"{s.branch:17s} q = {s.q.round(4)}  error {s.position_error_m:.1e} m")

lm = conebot.ik_numeric(arm, target, q0=[0, 0, 0, 0])
print(
    f"LM: converged={lm.converged} after {lm.iterations} iterations, "
    f"error {lm.position_error_m:.1e} m"
)

try:
    conebot.ik(arm, [5.0, 0.0, 1.0])
except conebot.UnreachableError as exc:
    print("unreachable:", exc.excess_m, "m outside the workspace")
