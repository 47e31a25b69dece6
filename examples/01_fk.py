"""Forward kinematics: the tool pose, the frames, the Jacobian and the level cone.

Run: python examples/01_fk.py
"""

import numpy as np

import conebot

arm = conebot.seed_arm()  # the paper's arm: d1 = a2 = a3 = a4 = 1 m, γ = 45°
T = conebot.fk(arm, [0, 0, 0, 0])
print("tool at home [m]:", T[:3, 3].round(6))  # (1.414214, 0, 0.585786)

# batched: any leading shape, one call
q = np.random.default_rng(0).uniform(-np.pi, np.pi, (1000, 4))
print("1000 poses:", conebot.fk(arm, q).shape)

# keep the cone level: q4 = γ − q2 − q3
q_level = conebot.level_configuration(arm, [0.3, 0.2, 0.1])
print("link-4 pitch [rad]:", float(conebot.link4_pitch(arm, q_level)))

J = conebot.jacobian(arm, q_level)  # (6, 4): rows [v; ω] in the base frame
print("rank of J:", np.linalg.matrix_rank(J))
rep = conebot.singularity_report(arm, q_level)
print(f"singularity: {rep.classification}, margin {rep.margin_m:.3f} m")
