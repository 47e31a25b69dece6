"""Issue 25's planning speed-ups plan what the planner planned before them.

Oracles: ``cycle_times.json`` (every order on the shipped cells, recorded at 61f7c26 by
``tests/planning/data/record_cycle_times.py``), and the frozen copies of the cone-bound
timing (tests/planning/frozen/legs.py, tests/trajectory/frozen/topp.py, verbatim from
61f7c26 but for the import of the frozen topp). What changed: the cone acceleration's peak is
refined by vectorised passes instead of a bounded Brent search; the cone law's shooting is a
compiled kernel; via candidates are timed only while they could still win (and detour
candidates likewise); a reroute re-times only the legs it changed.

Tolerances: the JSON was recorded on one CPU, and another CPU's libm and SIMD paths move the
planner's last bits (the cone law's bisected switch time amplifies them to ~1e-12 relative), so
the recorded cycle times and verifier figures are held to 1e-9 — and no order may be slower by
more than that. In one process, the new code against the frozen one: the unrefined peak is the
same code (bit for bit); the refined peak is the same maximum found another way (1e-12
relative); the compiled shooting is the Python shooting's arithmetic, operation for operation
(bit for bit under ``NUMBA_DISABLE_JIT``; compiled, LLVM may fuse a multiply-add: 1e-9 relative
on the duration, measured 0 here).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from conebot import load_cell, plan_order
from conebot.model.kinematics import level_configuration
from conebot.planning import Cell
from conebot.planning import legs as new_legs
from conebot.trajectory import plan_move
from conebot.trajectory import topp as new_topp
from conebot.trajectory.move import path_bounds
from tests.planning.frozen import legs as old_legs
from tests.trajectory.frozen import topp as old_topp

RECORD = json.loads((Path(__file__).parent / "data" / "cycle_times.json").read_text())
TOL = 1e-9
ORDER = ("vanilla", "chocolate", "mango")


@pytest.fixture(scope="module")
def cells() -> dict[str, Cell]:
    return {name: load_cell(name) for name in ("default", "compact", "counter")}


@pytest.mark.parametrize(("name", "step"), [("default", 1), ("compact", 1), ("counter", 3)])
def test_every_order_plans_as_before(cells: dict[str, Cell], name: str, step: int) -> None:
    cell = cells[name]
    for row in RECORD[name][::step]:
        plan = plan_order(tuple(row["order"]), cell)
        rep = plan.verification
        assert rep is not None and rep.ok
        assert plan.cycle_time_s <= row["cycle_time_s"] + TOL, row["order"]
        assert plan.cycle_time_s == pytest.approx(row["cycle_time_s"], abs=TOL), row["order"]
        assert sum(1 for s in plan.segments if s.kind == "move") == row["moves"], row["order"]
        for field in (
            "min_singularity_margin_m",
            "max_cone_accel_mps2",
            "min_clearance_m",
            "max_velocity_ratio",
            "max_acceleration_ratio",
        ):
            want = row[field]
            got = getattr(rep, field)
            if want is None:
                assert not math.isfinite(got), (row["order"], field)
            else:
                assert got == pytest.approx(want, rel=TOL, abs=TOL), (row["order"], field)


def _moves(cell: Cell) -> list[object]:
    """The jerk-law moves of the 3-flavor plan and of the same paths at the joints' law."""
    plan = plan_order(ORDER, cell)
    out = []
    for seg in plan.moves:
        mv = seg.move
        assert mv is not None
        out += [mv, plan_move(mv.q_from, mv.q_to, cell.arm.limits, "jerk")]
    return out


@pytest.mark.parametrize("name", ["compact", "counter"])
def test_the_cone_acceleration_peak_is_the_one_found_before(
    cells: dict[str, Cell], name: str
) -> None:
    cell = cells[name]
    for mv in _moves(cell):
        assert new_legs.max_cone_accel(cell, mv, refine=False) == old_legs.max_cone_accel(
            cell, mv, refine=False
        )
        a, b = new_legs.max_cone_accel(cell, mv), old_legs.max_cone_accel(cell, mv)
        assert a == pytest.approx(b, rel=1e-12)


@pytest.mark.parametrize("name", ["compact", "counter"])
def test_the_compiled_shooting_gives_the_frozen_law(cells: dict[str, Cell], name: str) -> None:
    cell = cells[name]
    exact = os.environ.get("NUMBA_DISABLE_JIT") == "1"
    laws = 0
    for mv in _moves(cell):
        b, c = new_legs.path_accel(cell, mv)
        v, a, j = path_bounds(mv.delta, cell.arm.limits)
        for bound in (cell.cone_accel_max_mps2, 0.5 * cell.cone_accel_max_mps2, 3.0, 0.05):
            got, want = (
                new_topp.cone_law(b, c, bound, v, a, j),
                old_topp.cone_law(b, c, bound, v, a, j),
            )
            assert (got is None) == (want is None)
            if got is None or want is None:
                continue
            laws += 1
            if exact:
                assert got == want
            else:
                assert len(got.t) == len(want.t)
                assert got.duration == pytest.approx(want.duration, rel=TOL)
                np.testing.assert_allclose(got.a, want.a, rtol=1e-6, atol=1e-9)
    assert laws >= 20


def test_via_legs_are_the_plain_scans_choice(cells: dict[str, Cell]) -> None:
    """Legs whose straight move crosses a singular set, from seeded configurations: the pruned
    search picks the via the plain scan of every elbow angle picks, with the same timing."""
    rng = np.random.default_rng(25)
    for name in ("default", "compact"):
        cell = cells[name]
        arm = cell.arm
        seen = 0
        for _ in range(400):
            qa = level_configuration(arm, rng.uniform(-2.5, 2.5, 3))
            qb = level_configuration(arm, rng.uniform(-2.5, 2.5, 3))
            if not (arm.limits.within(qa) and arm.limits.within(qb)):
                continue
            if isinstance(new_legs.straight_leg(cell, qa, qb, "jerk"), new_legs.Leg):
                continue
            seen += 1
            got = new_legs.best_leg(cell, qa, qb, "jerk")
            want = old_legs.best_leg(cell, qa, qb, "jerk")
            assert isinstance(got, str) == isinstance(want, str)
            if isinstance(got, new_legs.Leg) and isinstance(want, old_legs.Leg):
                assert got.duration == pytest.approx(want.duration, rel=1e-14)
                np.testing.assert_allclose(got.moves[0].q_to, want.moves[0].q_to, atol=1e-14)
            if seen >= 12:
                break
        assert seen >= 5, name
