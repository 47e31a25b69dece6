"""The continuous-time contact check."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from conebot.collision.contacts import check_collisions
from conebot.collision.pairs import make_pairs, pair_distances
from conebot.config import default_cell, load_cell
from conebot.model.shapes import link_capsules
from conebot.planning.planner import plan_order
from conebot.safety.obstacles import constant_velocity


def test_continuous_check_finds_what_10hz_sampling_misses() -> None:
    cell = default_cell()
    plan = plan_order(["mango"], cell)
    dwell = next(s for s in plan.segments if s.kind == "dwell")  # the arm at rest
    q = dwell.q_from
    seg, _ = link_capsules(cell.arm, q)
    mid = seg[1].mean(axis=0)  # middle of link 2
    # a 2 cm sphere crossing link 2 at 10 m/s, entirely between two 10 Hz samples
    t0 = dwell.start_s + 0.0123
    crossing = constant_velocity("dart", mid + [0, -0.5, 0], mid + [0, 0.5, 0], 0.02, t0, t0 + 0.1)
    ts = np.arange(0.0, plan.cycle_time_s, 0.1)
    qs = plan.evaluate(ts)[0]
    sampled = pair_distances(
        cell,
        [p for p in make_pairs(cell, [crossing]) if p.kind == "sphere"],
        [crossing],
        ts,
        qs,
    )
    assert np.all(sampled > 0)  # the 10 Hz check sees nothing
    rep = check_collisions(plan, cell, [crossing])
    assert not rep.collision_free
    assert rep.first_contact is not None and rep.first_contact.link == "link2"
    assert t0 + 0.04 < rep.first_contact.start_s < t0 + 0.05  # enters 0.45 m into its track
    assert rep.first_contact.end_s - rep.first_contact.start_s == pytest.approx(
        2 * math.sqrt((cell.geometry.link_radius[1] + 0.02) ** 2) / 10, rel=0.05
    )


def test_default_cells_are_collision_free_without_people() -> None:
    for name in ("default", "compact"):
        cell = load_cell(name)
        rep = check_collisions(plan_order(["vanilla", "chocolate", "mango"], cell), cell)
        assert rep.collision_free, (name, rep.first_contact)
        assert rep.min_distance_m > 0


def test_the_broad_phase_changes_nothing_but_the_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Link–box distances far above the clearance are only bounded from below; the report
    (minimum, its pair and time, the intervals) is the same as with every distance exact."""
    from conebot import load_cell, plan_order
    from conebot.collision import contacts
    from conebot.collision.clearance import Clearance

    cell = load_cell("counter")
    plan = plan_order(["mango"], cell)
    # a tighter clearance than the cell's so that there are intervals to compare too
    fast = check_collisions(plan, cell, (), Clearance(0.03))
    monkeypatch.setattr(contacts, "BROAD_MARGIN_M", math.inf)
    exact = check_collisions(plan, cell, (), Clearance(0.03))
    assert fast.intervals == exact.intervals and fast.intervals
    assert (fast.min_distance_m, fast.min_distance_t_s, fast.min_distance_pair) == (
        exact.min_distance_m,
        exact.min_distance_t_s,
        exact.min_distance_pair,
    )
    # the work differs now: the screen skips by the (bounded or exact) values it is given


@pytest.mark.parametrize(
    ("fixtures", "relaxed", "bad"),
    [
        (-0.01, (), "fixtures_m = -0.01"),
        (math.nan, (), "fixtures_m = nan"),
        (0.03, ((1.0, 2.0, "floor", 0.05),), "relaxed distance_m = 0.05"),
        (0.03, ((1.0, 2.0, "floor", -1e-3),), "relaxed distance_m = -0.001"),
    ],
)
def test_a_clearance_that_tightens_or_is_not_a_distance_is_refused(
    fixtures: float, relaxed: tuple[tuple[float, float, str, float], ...], bad: str
) -> None:
    from conebot import InputError
    from conebot.collision.clearance import Clearance

    with pytest.raises(InputError, match=re.escape(f"Clearance.{bad} is invalid")):
        Clearance(fixtures, relaxed)


def test_clearance_at_names_the_need_the_check_applies_where_windows_overlap() -> None:
    from conebot.collision.clearance import Clearance, need_of

    cell = load_cell("compact")
    pairs = make_pairs(cell, ())
    box = next(k for k, p in enumerate(pairs) if p.kind == "box")
    name = pairs[box].obstacle
    c = Clearance(0.03, ((1.0, 5.0, name, 0.02), (3.0, 8.0, name, 0.01)))
    need = need_of(pairs, c)
    for t, want in ((0.5, 0.03), (2.0, 0.02), (4.0, 0.01), (6.0, 0.01), (9.0, 0.03)):
        assert c.at(name, t) == want
        assert float(need(np.array([t]), np.array([box]))[0]) == want
