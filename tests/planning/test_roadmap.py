"""The roadmap fallback: random cells the other legs refused are served, re-checked by coal;
a walled-off goal and a spent budget are refused, saying why; the shipped cells never use it."""

from __future__ import annotations

import itertools
import os
from dataclasses import replace
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest

from conebot import InfeasibleError, load_cell, plan_order
from conebot.planning import Cell, Plan, planner, roadmap
from conebot.planning.legs import Leg, min_margins
from conebot.planning.planner import all_orders
from tests.planning.test_random_cells import COMPACT, _coal_min_clearance

# the five cells of test_random_cells' generator (seed 20261213, first 200) that the planner
# refused before the fallback although a level path exists ("link3 comes -0.027 m from rand0
# … no detour through 140 candidate via paths"): their random boxes and their order
REFUSED_BEFORE = {
    "cell49": (
        [
            ([0.1038, 0.2188, 0.2304], [0.049, 0.0659, 0.0458]),
            ([0.1945, 0.2154, 0.2327], [0.0293, 0.0523, 0.0201]),
            ([0.1865, 0.1975, 0.2109], [0.0618, 0.0574, 0.0789]),
        ],
        ["vanilla"],
    ),
    "cell106": (
        [
            ([0.3181, 0.0909, 0.3087], [0.0639, 0.0534, 0.0694]),
            ([0.1715, -0.2572, 0.269], [0.0527, 0.0698, 0.0681]),
        ],
        ["vanilla"],
    ),
    "cell108": (
        [
            ([0.16, 0.3113, 0.2446], [0.057, 0.0259, 0.0444]),
            ([0.2933, -0.0867, 0.285], [0.0496, 0.0471, 0.0511]),
        ],
        ["mango", "vanilla"],
    ),
    "cell130": (
        [
            ([0.3055, -0.0814, 0.2874], [0.0374, 0.0703, 0.0736]),
            ([0.149, 0.1846, 0.2869], [0.0371, 0.0425, 0.0771]),
        ],
        ["mango"],
    ),
    "cell136": (
        [
            ([0.155, 0.5281, 0.4607], [0.0355, 0.0413, 0.0275]),
            ([0.3113, -0.0705, 0.3416], [0.0739, 0.0393, 0.0777]),
            ([0.0996, -0.2114, 0.237], [0.0217, 0.0267, 0.0287]),
        ],
        ["chocolate"],
    ),
}
FULL = int(os.environ.get("CONEBOT_RANDOM_CELLS", "6")) >= 200
"""The full run (as test_random_cells'): all five cells; else one (~5 s each)."""
QUICK = ("cell49",)


def _cell(tmp: Path, name: str, boxes: list[tuple[list[float], list[float]]]) -> Cell:
    text = "".join(
        f'\n[[geometry.box]]\nname = "rand{k}"\ncenter_m = {c}\nsize_m = {s}\n'
        for k, (c, s) in enumerate(boxes)
    )
    p = tmp / f"{name}.toml"
    p.write_text(COMPACT + text)
    return load_cell(p)


def _leg_plan(plan: Plan, leg: Leg) -> Plan:
    """The emitted plan's moves of one leg (found by its ends), as a plan of their own."""
    segs = plan.segments
    k = next(
        i
        for i, sg in enumerate(segs)
        if np.array_equal(sg.q_from, leg.moves[0].q_from)
        and np.array_equal(segs[i + len(leg.moves) - 1].q_to, leg.moves[-1].q_to)
    )
    part = segs[k : k + len(leg.moves)]
    t0 = part[0].start_s
    part = tuple(replace(sg, start_s=sg.start_s - t0) for sg in part)
    end = part[-1].start_s + part[-1].duration_s
    return Plan(plan.order, plan.cell_name, plan.law, part, (), end, 0.0, ())


class _Spy(roadmap.Fallback):
    """The fallback, recording what it returned."""

    results: ClassVar[list[Leg | str]] = []

    def __call__(self, qa: np.ndarray, qb: np.ndarray, why: str) -> Leg | str:
        out = super().__call__(qa, qb, why)
        _Spy.results.append(out)
        return out


class _Off(roadmap.Fallback):
    def __call__(self, qa: np.ndarray, qb: np.ndarray, why: str) -> Leg | str:
        return why


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(
            k,
            marks=()
            if FULL or k in QUICK
            else pytest.mark.skip(reason="the full run only: CONEBOT_RANDOM_CELLS=200"),
        )
        for k in sorted(REFUSED_BEFORE)
    ],
)
def test_a_previously_refused_cell_is_served(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("coal")
    boxes, order = REFUSED_BEFORE[name]
    cell = _cell(tmp_path, name, boxes)
    monkeypatch.setattr(planner, "Fallback", _Off)
    with pytest.raises(InfeasibleError, match="no detour"):
        plan_order(order, cell)
    monkeypatch.setattr(planner, "Fallback", _Spy)
    _Spy.results = []
    plan = plan_order(order, cell)
    legs = [r for r in _Spy.results if isinstance(r, Leg)]
    assert legs and all(lg.kind == "roadmap" for lg in legs)
    rep = plan.verification
    assert rep is not None and rep.ok
    assert rep.min_singularity_margin_m >= cell.singularity_margin_m
    assert plan.cycle_time_s <= cell.max_cycle_s
    for lg in legs:  # the fallback's moves as emitted, by coal (not conebot's kernels), at 1 ms
        worst = _coal_min_clearance(_leg_plan(plan, lg), cell)
        assert worst >= cell.clearance_m - 1e-6, f"coal finds {worst:.4g} m"


def test_a_partition_between_the_cone_and_the_nozzles_is_passed_near_the_base(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a full-height wall from 0.15 m off the base axis outward, between the cone station and
    # the nozzles: no lift or single via gets past it; the lattice finds the way round its
    # inner edge, the links leaning back over the base
    pytest.importorskip("coal")
    p = tmp_path / "partition.toml"
    p.write_text(
        COMPACT + '\n[[geometry.box]]\nname = "partition"\ncenter_m = [0.3215, 0.4766, '
        "0.6]\nsize_m = [0.85, 0.02, 1.2]\nrpy_deg = [0.0, 0.0, 56.0]\n"
    )
    cell = load_cell(p)
    monkeypatch.setattr(planner, "Fallback", _Spy)
    _Spy.results = []
    plan = plan_order(["vanilla"], cell)
    legs = [r for r in _Spy.results if isinstance(r, Leg)]
    assert len(legs) >= 2  # cone → vanilla, and home → cone
    assert plan.verification is not None and plan.verification.ok
    for lg in legs:
        worst = _coal_min_clearance(_leg_plan(plan, lg), cell)
        assert worst >= cell.clearance_m - 1e-6, f"coal finds {worst:.4g} m"


def test_roadmap_legs_keep_limits_margin_and_clearance(compact: Cell) -> None:
    # a leg the straight move serves too: the roadmap's own path keeps every bound
    lat = roadmap.build_lattice(compact, "jerk")
    qa, qb = compact.station("home").options[0], compact.station("mango").options[0]
    leg = roadmap.roadmap_leg(lat, qa, qb)
    assert isinstance(leg, Leg) and leg.kind == "roadmap"
    moves = leg.moves
    assert np.allclose(moves[0].q_from, qa) and np.allclose(moves[-1].q_to, qb)
    for a, b in itertools.pairwise(moves):
        assert np.array_equal(a.q_to, b.q_from)  # rest to rest, through the vias
    for mv in moves:
        assert compact.arm.limits.within(mv.q_from) and compact.arm.limits.within(mv.q_to)
    qa_all = np.array([mv.q_from for mv in moves])
    qb_all = np.array([mv.q_to for mv in moves])
    assert np.all(min_margins(compact, qa_all, qb_all) >= compact.singularity_margin_m)
    assert roadmap.exactly_clear(compact, moves)


def test_a_walled_off_goal_is_refused_after_an_exhaustive_search(compact: Cell) -> None:
    # every configuration with q1 between home's and the cone's collides (as a full-height
    # partition on that side of the base would make it): the search finds no lattice path
    lat = roadmap.build_lattice(compact, "jerk")
    q1 = lat.q[:, 0]
    qa, qb = compact.station("home").options[0], compact.station("cone").options[0]
    band = (q1 > min(qa[0], qb[0]) + 0.3) & (q1 < max(qa[0], qb[0]) - 0.3)
    free = lat.free & ~band
    walled = roadmap.Lattice(compact, "jerk", lat.axes, lat.q, free, roadmap._lattice_edges(free))
    why = roadmap.roadmap_leg(walled, qa, qb)
    assert isinstance(why, str)
    assert f"no level path on the {roadmap.LATTICE_POINTS}³ joint lattice" in why
    assert "searched exhaustively" in why


def test_a_spent_budget_is_refused_naming_it(
    compact: Cell, monkeypatch: pytest.MonkeyPatch
) -> None:
    lat = roadmap.build_lattice(compact, "jerk")
    monkeypatch.setattr(roadmap, "EXACT_CHECK_BUDGET", 0)
    qa, qb = compact.station("home").options[0], compact.station("mango").options[0]
    why = roadmap.roadmap_leg(lat, qa, qb)
    assert isinstance(why, str) and "within the budget" in why and "0 exact move checks" in why


def test_ends_across_a_singular_set_are_refused_at_once(compact: Cell) -> None:
    # r (the TCP's radial coordinate) and sin(elbow angle) vanish only on singular sets
    home, customer = compact.station("home"), compact.station("customer")
    up, down = (
        home.options[home.branches.index(b)] for b in ("front-elbow-up", "front-elbow-down")
    )
    back = customer.options[customer.branches.index("back-elbow-up")]
    assert "opposite ways" in str(roadmap.separated(compact, up, down))
    assert "opposite sides of the base axis" in str(roadmap.separated(compact, up, back))
    assert roadmap.separated(compact, up, customer.options[0]) is None


@pytest.mark.parametrize("name", ["default", "compact", "counter"])
def test_the_shipped_cells_never_use_the_fallback(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # where the planner asks it at all (IK branches on opposite sides of a singular set), it
    # refuses at once without building a lattice, so every plan is the one it was before
    cell = load_cell(name)

    def build(*args: object) -> roadmap.Lattice:
        raise AssertionError("the fallback built a lattice on a shipped cell")

    monkeypatch.setattr(roadmap, "build_lattice", build)
    monkeypatch.setattr(planner, "Fallback", _Spy)
    _Spy.results = []
    orders = all_orders(cell)
    for order in orders[:: 1 if name == "default" else 13]:
        plan_order(order, cell)
    assert all(isinstance(r, str) and "no level path" in r for r in _Spy.results)
