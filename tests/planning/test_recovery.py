"""Recovery moves: from wherever the arm stopped, a verified move home — and the verifier
refuses a recovery that does not start where the arm is, does not end at the goal, tips the
cone further, or runs into a fixture."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.errors import InfeasibleError
from conebot.model.kinematics import fk
from conebot.planning import plan_order
from conebot.planning.recovery import RECOVERY_SCALE, plan_recovery
from conebot.planning.stops import Recovery
from conebot.planning.verify import verify_plan

CELLS = ("default", "compact", "counter")


def _mid_move_points(name: str, n: int = 6) -> list[np.ndarray]:
    cell = load_cell(name)
    plan = plan_order(cell.menu[:3], cell)
    rng = np.random.default_rng(11)
    out = []
    for seg in plan.moves:
        t = seg.start_s + rng.uniform(0.05, 0.95) * seg.duration_s
        out.append(plan.evaluate([t])[0][0])
    return out[:n]


@pytest.mark.parametrize("name", CELLS)
def test_from_every_move_of_an_order_a_verified_recovery_reaches_home(name: str) -> None:
    cell = load_cell(name)
    near = tuple(n for n, s in cell.stations.items() if s.near)
    for q in _mid_move_points(name):
        plan = plan_recovery(cell, q, payload_kg=0.1, near=near)
        rep = plan.verification
        assert rep is not None and rep.ok, rep.failures if rep else None
        q0, _, _, _ = plan.evaluate([0.0])
        q1, qd1, _, _ = plan.evaluate([plan.cycle_time_s], "left")
        np.testing.assert_array_equal(q0[0], q)  # starts exactly where the arm is
        homes = cell.station("home").options
        assert min(np.max(np.abs(q1[0] - h)) for h in homes) < 1e-9
        assert np.max(np.abs(qd1)) < 1e-12  # at rest
        # planned at the slower limits (the verifier holds it to the full ones): the cone-bound
        # jerk law (topp.cone_law) overshoots its velocity bound by up to 1e-4 relative
        assert rep.max_velocity_ratio <= RECOVERY_SCALE * (1 + 1e-3)
        # level all the way, by FK on a dense grid (independent of the verifier's instants)
        t = np.linspace(0, plan.cycle_time_s, 400)
        pitch = np.arcsin(np.clip(fk(cell.arm, plan.evaluate(t)[0])[:, 2, 0], -1, 1))
        assert np.max(np.abs(pitch)) < 1e-9


def test_a_recovery_is_checked_against_where_the_arm_really_is() -> None:
    cell = load_cell("compact")
    q = _mid_move_points("compact")[2]
    plan = plan_recovery(cell, q)
    elsewhere = Recovery(q + np.array([0.0, 0.01, 0.0, 0.0]), "home")
    bad = verify_plan(plan, cell, recovery=elsewhere)
    assert not bad.ok and any("does not start at rest where the arm is" in f for f in bad.failures)
    other = Recovery(q, "cone")
    bad = verify_plan(plan, cell, recovery=other)
    assert not bad.ok and any("does not end at cone" in f for f in bad.failures)
    # an order's plan is no recovery: it serves an order
    order = plan_order(["mango"], cell)
    rec = Recovery(order.arrivals[0][1], "home")
    assert any("serves no order" in f for f in verify_plan(order, cell, recovery=rec).failures)


def test_a_cone_tilted_at_the_start_may_not_tilt_further() -> None:
    cell = load_cell("compact")
    q = _mid_move_points("compact")[1].copy()
    q[3] += 0.01  # the wrist 0.01 rad off level (a tracking error)
    plan = plan_recovery(cell, q)
    assert plan.verification is not None and plan.verification.ok
    assert plan.verification.level_error_max_rad <= 0.01 + 1e-9
    # the same move claimed from a level start: the verifier sees the tilt
    level = Recovery(_mid_move_points("compact")[1], "home")
    assert not verify_plan(plan, cell, recovery=level).ok


def test_no_recovery_from_outside_the_limits_or_through_a_fixture() -> None:
    cell = load_cell("compact")
    q = cell.station("home").q.copy()
    q[0] = np.radians(179.0)
    with pytest.raises(InfeasibleError, match=r"joint 1 is at 179\.000°, outside its limits"):
        plan_recovery(cell, q)
    # a box put where the cone is at home: every way home ends in it
    start = cell.station("customer").q
    tcp = fk(cell.arm, cell.station("home").q)[:3, 3]
    wall = dataclasses.replace(
        cell.geometry.boxes[0], name="new wall", center=tcp, half=np.array([0.03, 0.03, 0.03])
    )
    blocked = dataclasses.replace(
        cell, geometry=dataclasses.replace(cell.geometry, boxes=(*cell.geometry.boxes, wall))
    )
    with pytest.raises(
        InfeasibleError,
        match=r"no verified recovery from .* to home: .*(cone|"
        r"link \d) would come -?[\d.e-]+ m from new wall",
    ):
        plan_recovery(blocked, start)


def test_a_recovery_at_the_goal_is_a_verified_standstill() -> None:
    cell = load_cell("compact")
    plan = plan_recovery(cell, cell.station("home").q)
    assert plan.cycle_time_s == 0.0 and plan.verification is not None
    assert plan.verification.ok, plan.verification.failures
