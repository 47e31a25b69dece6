"""The layout search: at least as fast as the shipped cell, its TOML loads and verifies; the
TOML writer round-trips the shipped cells; bad bounds and budgets are refused."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from conebot import load_cell, plan_order
from conebot.errors import InputError
from conebot.planning import Cell
from conebot.sweep.layout import (
    LayoutResult,
    cell_document,
    dump_toml,
    search_layout,
    spacing_deficit,
)
from conebot.sweep.layout_space import LayoutSpace, candidate_document, layout_space
from tests.sweep.conftest import LAYOUT_BUDGET, LAYOUT_ORDERS


def test_the_search_is_at_least_as_fast_and_its_toml_verifies(
    compact: Cell, space: LayoutSpace, serial_layout: LayoutResult, tmp_path: Path
) -> None:
    shipped = max(plan_order(o, compact).cycle_time_s for o in LAYOUT_ORDERS)  # independent
    assert len(serial_layout.candidates) == LAYOUT_BUDGET
    assert serial_layout.candidates[0].worst_cycle_s == shipped  # the shipped layout, member 0
    best = serial_layout.best
    assert best.worst_cycle_s <= shipped
    # distinct candidates were really tried, each planned or refused with a reason
    assert len({tuple(c.x) for c in serial_layout.candidates}) == LAYOUT_BUDGET
    assert all(c.feasible or c.reason for c in serial_layout.candidates)
    path = tmp_path / "best.toml"
    path.write_text(dump_toml(candidate_document(space, best.x)), encoding="utf-8")
    cell = load_cell(str(path))
    for o in LAYOUT_ORDERS:
        plan = plan_order(o, cell)
        assert plan.verification is not None and plan.verification.ok
    assert max(plan_order(o, cell).cycle_time_s for o in LAYOUT_ORDERS) == best.worst_cycle_s
    for i, name in enumerate(space.stations):
        np.testing.assert_array_equal(cell.station_tcp(name), best.x[3 * i : 3 * i + 3])


@pytest.mark.parametrize("name", ["default", "compact"])
def test_the_toml_writer_round_trips_the_shipped_cells(name: str) -> None:
    doc = cell_document(name)
    assert tomllib.loads(dump_toml(doc)) == doc


def test_links_vary_within_their_range(compact: Cell) -> None:
    sp = layout_space(compact, cell_document("compact"), "links", orders=LAYOUT_ORDERS)
    assert sp.stations == () and sp.links
    np.testing.assert_allclose(sp.lower, [0.24, 0.224, 0.08])
    np.testing.assert_allclose(sp.upper, [0.36, 0.336, 0.12])
    doc = candidate_document(sp, np.array([0.31, 0.29, 0.11]))
    assert (doc["arm"]["a2_m"], doc["arm"]["a3_m"], doc["arm"]["a4_m"]) == (0.31, 0.29, 0.11)


def test_nozzle_spacing_by_hand(space: LayoutSpace) -> None:
    x = space.start.copy()
    i, j = space.stations.index("vanilla"), space.stations.index("chocolate")
    x[3 * i : 3 * i + 3] = x[3 * j : 3 * j + 3] + [0.0, 0.05, 0.0]  # 5 cm from chocolate
    assert spacing_deficit(space, x) == pytest.approx(0.12 - 0.05)
    assert spacing_deficit(space, space.start) == 0.0  # shipped nozzles are ≥ 0.187 m apart


def test_bounds_that_exclude_every_station_are_refused(compact: Cell) -> None:
    doc = cell_document("compact")
    far = {n: ([5.0, 5.0, 5.0], [6.0, 6.0, 6.0]) for n in compact.stations}
    with pytest.raises(
        InputError,
        match=r"bounds of station 'cone' .* hold no position the "
        "arm 'compact' can reach",
    ):
        layout_space(compact, doc, boxes=far)
    with pytest.raises(InputError, match="lower ≤ upper"):
        layout_space(compact, doc, boxes={"cone": ([0.1, 0.4, 0.2], [0.0, 0.3, 0.1])})
    with pytest.raises(InputError, match="vary = 'everything'"):
        layout_space(compact, doc, "everything")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="span_m"):
        layout_space(compact, doc, span_m=[0.1, -0.1, 0.0])


def test_bad_budgets_and_seeds_are_refused(space: LayoutSpace) -> None:
    with pytest.raises(InputError, match="budget = 4"):
        search_layout(space, 4)
    with pytest.raises(InputError, match="seed = -2"):
        search_layout(space, 5, seed=-2)


def test_candidates_the_motors_cannot_hold_are_refused_naming_the_torque(compact: Cell) -> None:
    """Torque is a constraint of the search: the same layout with a 1.6 N·m joint-2 motor
    (the shipped one gives 12) is infeasible, and its reason names the joint and the limit."""
    import copy

    from conebot.sweep.layout import evaluate_candidate

    doc = cell_document("compact")
    assert doc["arm"]["dynamics"]["torque_max_nm"][1] == 12.0
    weak = copy.deepcopy(doc)
    weak["arm"]["dynamics"]["torque_max_nm"][1] = 1.6
    for d, feasible in ((doc, True), (weak, False)):
        sp = layout_space(compact, d, "links", orders=LAYOUT_ORDERS)
        c = evaluate_candidate((sp, sp.start))
        assert c.feasible is feasible, c.reason
    assert "over its limit 1.6 N·m" in c.reason and "arm.dynamics.torque_max_nm" in c.reason
    # what the least demanding branch needs at the cone station (the one the plan uses):
    # gravity with the empty cone (RNEA, tested against pinocchio) plus Coulomb friction
    import conebot

    plan = plan_order(LAYOUT_ORDERS[0], compact)
    cone = next(g for g in plan.segments if g.kind == "dwell").q_from
    dyn = compact.arm.dynamics
    assert dyn is not None
    tau = conebot.inverse_dynamics(
        compact.arm, cone, np.zeros(4), np.zeros(4), dyn.payload.cone_mass
    )
    need = abs(tau[1]) + dyn.motors[1].coulomb
    want = f"stations.cone: the motors cannot hold the arm here: joint 2 needs {need:.4g} N·m"
    assert want in c.reason
