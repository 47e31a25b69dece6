"""No emitted plan touches a fixture: seeded random cells, re-checked densely with coal.

Random boxes are dropped around and between the stations of the compact cell (some block the
straight moves, some a station itself). Every order is either refused with a reason (a cell
error or an infeasible order) or planned; every plan is re-checked by coal, independently of
conebot's kernels and of its continuous check, at ≤ 1 ms steps: every link and the cone keep
the cell's clearance from every box and the floor. ``CONEBOT_RANDOM_CELLS`` sets how many cells
(default 6 in CI, ~10 s each with coal at 1 ms; 200 for the full run the issue asks for).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from conebot import ConfigError, InfeasibleError, load_cell, plan_order
from conebot.model.shapes import link_capsules
from conebot.planning import Cell, Plan
from tests.oracles import coal_at, coal_capsule, coal_distance

N_CELLS = int(os.environ.get("CONEBOT_RANDOM_CELLS", "6"))
COMPACT = (Path(__file__).parents[2] / "src/conebot/data/compact.toml").read_text()
DENSE_DT_S = 1e-3
SEED = 20261213
"""The generator's seed (shared with ``benchmarks/bench_random_cells.py``)."""


def _random_cell(rng: np.random.Generator, tmp: Path, k: int) -> Path:
    base = load_cell("compact")
    names = list(base.stations)
    boxes = []
    for b in range(int(rng.integers(1, 4))):
        if rng.random() < 0.5:  # between two stations: often blocks a straight move
            a, c = rng.choice(names, 2, replace=False)
            f = rng.uniform(0.35, 0.65)
            center = (1 - f) * base.station_tcp(a) + f * base.station_tcp(c)
            center += rng.normal(0, 0.04, 3)
        else:  # anywhere in the counter's volume
            center = rng.uniform([-0.7, -0.7, 0.0], [0.7, 0.7, 0.8])
        size = rng.uniform(0.02, 0.08, 3)
        boxes.append(
            f'[[geometry.box]]\nname = "rand{b}"\ncenter_m = {center.round(4).tolist()}\n'
            f"size_m = {size.round(4).tolist()}\n"
        )
    p = tmp / f"cell{k}.toml"
    p.write_text(COMPACT + "\n" + "\n".join(boxes))
    return p


def _coal_min_clearance(plan: Plan, cell: Cell) -> float:
    """Smallest distance from a link or the cone to a box or the floor, by coal, every 1 ms."""
    import coal

    t = np.arange(0.0, plan.cycle_time_s, DENSE_DT_S)
    seg, cone = link_capsules(cell.arm, plan.evaluate(t)[0])
    g = cell.geometry
    worst = np.inf
    boxes = [(coal.Box(*(2 * b.half)), coal_at(b.center, b.rotation)) for b in g.boxes]
    sphere = coal.Sphere(g.cone_radius)
    for k in range(len(t)):
        shapes = [
            coal_capsule(seg[k, i, 0], seg[k, i, 1], g.link_radius[i])
            for i in range(4)
            if np.linalg.norm(seg[k, i, 1] - seg[k, i, 0]) > 1e-12
        ]
        shapes.append((sphere, coal_at(cone[k])))
        for geom, T in shapes:
            for box, Tb in boxes:
                worst = min(worst, coal_distance(geom, T, box, Tb))
        if g.floor is not None:  # links 2–4 and the cone above the floor, in closed form
            low = min(
                float(seg[k, 1:, :, 2].min() - max(g.link_radius[1:])),
                float(cone[k, 2] - g.cone_radius),
            )
            worst = min(worst, low - g.floor.offset)
    return float(worst)


def test_no_emitted_plan_touches_a_fixture(tmp_path: Path) -> None:
    pytest.importorskip("coal")
    rng = np.random.default_rng(SEED)
    planned = refused = 0
    for k in range(N_CELLS):
        path = _random_cell(rng, tmp_path, k)
        order = list(rng.choice(["vanilla", "chocolate", "mango"], int(rng.integers(1, 3))))
        try:
            cell = load_cell(path)
            plan = plan_order(order, cell)
        except (ConfigError, InfeasibleError) as exc:
            assert str(exc).strip()  # refused with a reason
            refused += 1
            continue
        planned += 1
        rep = plan.verification
        assert rep is not None and rep.ok
        worst = _coal_min_clearance(plan, cell)
        assert worst >= cell.clearance_m - 1e-6, f"cell {k} {order}: coal finds {worst:.4g} m"
    assert planned >= 1 and refused >= 1, (planned, refused)  # both outcomes are exercised
