"""The planner: every order on the shipped cells, optimal branches, infeasibility with reasons."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conebot import InfeasibleError, InputError, OrderError
from conebot.model.cell import Cell
from conebot.planning.planner import all_orders, plan_order
from conebot.planning.verify import verify_plan


def test_every_order_on_the_default_cell(cell: Cell) -> None:
    orders = all_orders(cell)
    assert len(orders) == 39
    a = np.array(cell.arm.limits.acceleration)
    for order in orders:
        plan = plan_order(order, cell)
        rep = verify_plan(plan, cell)
        assert rep.ok, (order, rep.failures)
        assert plan.cycle_time_s <= 60.0
        assert rep.limits_ok and rep.max_acceleration_ratio <= 1 + 1e-9
        assert rep.level_error_max_rad <= 1e-9
        # every bang-bang move: T = max_j 2·√(|Δq_j| / a_j), joint 4 included
        for seg in plan.moves:
            T = float(np.max(2 * np.sqrt(np.abs(seg.q_to - seg.q_from) / a)))
            assert seg.duration_s == pytest.approx(T, rel=1e-9)
        # route: home, cone, the flavors in order, customer, home
        assert [s for s, _ in plan.arrivals] == ["home", "cone", *order, "customer", "home"]


def test_three_flavor_timeline(cell: Cell) -> None:
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    # home → cone: Δq = (π/2, 0.2, 0.2, −0.4); joint 1 dominates: 2·√((π/2)/(10°/s²)) = 6 s
    assert plan.moves[0].duration_s == pytest.approx(6.0, rel=1e-12)
    # dwells as in data/default.toml: 2 + 3·3 + 2 s
    assert sum(s.duration_s for s in plan.segments if s.kind == "dwell") == pytest.approx(13.0)
    t = np.array([s.start_s for s in plan.segments])
    assert np.all(np.diff(t) > 0)
    ts, q, qd, qdd = plan.sample(0.01)
    assert ts[-1] == pytest.approx(plan.cycle_time_s) and np.all(np.diff(ts) > 0)
    np.testing.assert_allclose(q[0], q[-1], atol=1e-12)  # back home: the next cycle can start
    assert q.shape == qd.shape == qdd.shape == (len(ts), 4)


def test_compact_cell_meets_its_27_s_goal(compact: Cell) -> None:
    plan = plan_order(["vanilla", "chocolate", "mango"], compact)
    rep = verify_plan(plan, compact)
    assert rep.ok, rep.failures
    assert plan.cycle_time_s < 27.0
    assert compact.cone_accel_max_mps2 is not None
    assert rep.max_cone_accel_mps2 <= compact.cone_accel_max_mps2 * (1 + 1e-9)
    assert rep.max_cone_accel_mps2 > 0.999 * compact.cone_accel_max_mps2  # bound is active
    assert plan.cone_slowdown_s > 0
    assert rep.max_jerk_ratio <= 1 + 1e-9 and rep.max_velocity_ratio <= 1 + 1e-9


def test_compact_branch_choice_is_optimal(compact: Cell) -> None:
    """Exhaust every combination of branches by brute force; the DP must pick the best by the
    ranking cost (legs under the uniform cone slow-down), and the final plan (its moves then
    timed by the shaped law) is never slower than that."""
    import itertools

    from conebot.planning.legs import best_leg as _leg
    from conebot.planning.stops import route

    order = ("mango",)
    stops = route(order)
    opts = [compact.station(s).options for s in stops]
    best = math.inf
    for combo in itertools.product(*[range(len(o)) for o in opts]):
        if combo[0] != combo[-1]:
            continue
        total = 0.0
        for i in range(len(stops) - 1):
            lg = _leg(compact, opts[i][combo[i]], opts[i + 1][combo[i + 1]], "jerk")
            if isinstance(lg, str):
                total = math.inf
                break
            total += lg.duration
        if total < best:
            best, best_combo = total, combo
    plan = plan_order(order, compact)
    chosen = tuple(
        compact.station(s).branches.index(b) for s, b in zip(stops, plan.branches, strict=True)
    )
    ranked = sum(
        _leg(compact, opts[i][chosen[i]], opts[i + 1][chosen[i + 1]], "jerk").duration
        for i in range(len(stops) - 1)
    )  # type: ignore[union-attr]
    assert ranked == pytest.approx(best, rel=1e-12), (chosen, best_combo)
    dwell = sum(s.duration_s for s in plan.segments if s.kind == "dwell")
    assert plan.cycle_time_s - dwell <= best * (1 + 1e-12)
    assert plan.cycle_time_s - dwell < best - 0.3  # the shaped law wins ≥ 0.3 s on this order


def test_cycle_limit_makes_an_order_infeasible(cell: Cell) -> None:
    tight = dataclasses.replace(cell, max_cycle_s=30.0)
    with pytest.raises(InfeasibleError, match=r"takes 31\.6\d+ s .* over its max_cycle_s = 30 s"):
        plan_order(["mango"], tight)


def test_bad_orders(cell: Cell) -> None:
    with pytest.raises(OrderError, match="unknown flavor 'kiwi'"):
        plan_order(["kiwi"], cell)
    with pytest.raises(OrderError, match="got 4"):
        plan_order(["mango"] * 4, cell)


def test_a_move_that_must_cross_the_base_axis_is_infeasible_with_the_reason(cell: Cell) -> None:
    """Vanilla reaching back over the base (r < 0) from a cone station in front (r > 0): every
    path between them crosses the base axis, so no via can help and the order is refused."""
    import math

    from conebot import level_configuration
    from conebot.model.cell import Station
    from conebot.model.singularity import level_radial

    q_back = level_configuration(cell.arm, [0.0, 2.0, 0.9])
    assert float(level_radial(cell.arm, q_back[:3])) < -0.05  # behind the base axis
    st = cell.station("vanilla")
    stations = dict(cell.stations)
    stations["vanilla"] = Station("vanilla", q_back[None, :], ("joints",), None, st.dwell_s)
    bad = dataclasses.replace(cell, stations=stations)
    with pytest.raises(
        InfeasibleError,
        match=r"cone → vanilla: the straight move passes .* from a "
        r"singular set .* and no via configuration avoids it",
    ):
        plan_order(["vanilla"], bad)
    assert math.isfinite(plan_order(["mango"], bad).cycle_time_s)  # other orders still plan


def test_cycles_chain_on_the_same_home_branch(compact: Cell) -> None:
    first = plan_order(["mango"], compact)
    home = first.arrivals[-1][1]
    for order in (["vanilla"], ["chocolate", "mango", "vanilla"]):
        nxt = plan_order(order, compact, home_q=home)
        np.testing.assert_allclose(nxt.arrivals[0][1], home, atol=0)
        np.testing.assert_allclose(nxt.arrivals[-1][1], home, atol=0)
    with pytest.raises(InputError, match=r"home_q = .* is not one of the home station"):
        plan_order(["mango"], compact, home_q=[0, 0, 0, 0])


@pytest.mark.parametrize(
    ("bound", "orders"), [(0.1, slice(0, 39, 4)), (0.02, slice(0, 39, 7)), (0.2, slice(3, 39, 7))]
)
def test_a_binding_cone_bound_is_met_not_refused(cell: Cell, bound: float, orders: slice) -> None:
    """Bug (issue 10): the peak search read breakpoints as right limits while the true peak
    was a left limit, so the verifier saw 5.6e-8 over the bound and every order was refused."""
    import dataclasses

    from conebot.planning.legs import max_cone_accel
    from conebot.planning.planner import all_orders

    slow = dataclasses.replace(cell, cone_accel_max_mps2=bound, max_cycle_s=1000.0)
    for order in all_orders(slow)[orders]:
        plan = plan_order(order, slow, law="bang-bang")
        rep = plan.verification
        assert rep is not None and rep.ok
        assert bound * (1 - 1e-6) <= rep.max_cone_accel_mps2 <= bound * (1 + 1e-9)  # binding
        peaks = [max_cone_accel(slow, s.move) for s in plan.moves if s.move is not None]
        assert max(peaks) <= bound * (1 + 1e-9)
