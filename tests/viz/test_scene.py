"""The drawn scene: links in contact turn red."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from conebot.config import default_cell
from conebot.planning.planner import plan_order
from conebot.safety.obstacles import constant_velocity


def test_links_in_contact_are_drawn_red(tmp_path: Path) -> None:
    """Render with a sphere touching link 2, sample the pixels where link 2 projects."""
    from conebot.model.shapes import link_capsules

    cell = default_cell()
    q = cell.station("vanilla").q
    seg, _ = link_capsules(cell.arm, q)
    mid = seg[1].mean(axis=0)

    def link2_pixels(contact: bool) -> np.ndarray:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from mpl_toolkits.mplot3d import proj3d

        from conebot.viz.scene import cell_bounds, draw_arm, draw_cell, new_figure, set_equal

        fig, ax = new_figure((600, 500))
        FigureCanvasAgg(fig)
        draw_cell(ax, cell, labels=False)
        draw_arm(ax, cell, q, contact=[False, contact, False, False, False])
        set_equal(ax, *cell_bounds(cell))
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3]
        pts = [seg[1][0] + f * (seg[1][1] - seg[1][0]) for f in (0.35, 0.5, 0.65)]
        px = []
        for p in pts:
            x2, y2, _ = proj3d.proj_transform(*p, ax.get_proj())
            X, Y = ax.transData.transform((x2, y2))
            px.append(img[round(img.shape[0] - Y), round(X)])
        return np.array(px, dtype=float)

    red = link2_pixels(True)
    clear = link2_pixels(False)
    assert np.all(red[:, 0] > 180) and np.all(red[:, 1] < 90) and np.all(red[:, 2] < 90)
    assert not np.any((clear[:, 0] > 180) & (clear[:, 1] < 90) & (clear[:, 2] < 90))
    # and the animation marks contact from the collision kernels
    plan = plan_order(["vanilla"], cell)
    dwell = next(s for s in plan.segments if s.kind == "dwell" and s.origin == "vanilla")
    ob = constant_velocity("hand", mid, mid, 0.2, dwell.start_s, dwell.start_s + dwell.duration_s)
    from conebot.viz.animate import animate_cycle

    out, _ = animate_cycle(plan, cell, tmp_path / "c.gif", fps=1, obstacles=[ob], size=(320, 280))
    assert out.stat().st_size > 1000
