"""Pictures: draw the arm and the joint profiles into your own matplotlib figure.

Run: python examples/06_pictures.py   (needs pip install 'conebot[viz]'; writes two PNGs)
"""

import matplotlib

matplotlib.use("Agg")  # this script draws off-screen; in Jupyter leave the backend alone
import matplotlib.pyplot as plt

import conebot
from conebot.viz.render import plot_arm, plot_profiles

cell = conebot.load_cell("default")
plan = conebot.plan_order(["vanilla", "mango"], cell)

fig = plt.figure(figsize=(6, 5))
ax = fig.add_subplot(projection="3d")
plot_arm(cell, cell.station("vanilla").q, ax=ax, frames=True)  # draws into your axes
fig.savefig("arm.png")

fig = plot_profiles(plan, cell)  # or a new figure, returned
fig.savefig("profiles.png")
print("wrote arm.png and profiles.png")
