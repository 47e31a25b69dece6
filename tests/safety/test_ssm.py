"""Speed-and-separation monitoring: the protective distance held, stops and resumption."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot.collision.pairs import make_pairs, pair_distances
from conebot.config import load_cell
from conebot.model.cell import Cell, SsmParams
from conebot.planning.planner import plan_order
from conebot.safety.obstacles import MovingSphere, constant_velocity
from conebot.safety.ssm import monitor_plan, protective_distance
from tests.helpers import hand_over_station


def _dense_check(safe, cell: Cell, person: MovingSphere, params: SsmParams) -> float:  # type: ignore[no-untyped-def]
    """Independent re-check between and at the ticks: min over moving instants of d − S_p."""
    from conebot.safety.ssm import _move_params

    t = np.union1d(safe.t, 0.5 * (safe.t[1:] + safe.t[:-1]))
    q, sigma = safe.configuration_at(t)
    pairs = [p for p in make_pairs(cell, [person]) if p.kind == "sphere"]
    d = pair_distances(cell, pairs, [person], t, q).min(axis=1)
    rate = np.interp(t, safe.t, safe.rate)
    starts, vb, beta = _move_params(safe.plan, cell, params)
    k = np.clip(np.searchsorted(starts, sigma, side="right") - 1, 0, len(starts) - 1)
    moving = (rate > 0) & np.isfinite(beta[k]) & (vb[k] > 0)
    sp = np.array(
        [
            protective_distance(params, di, ri, vb[ki], beta[ki])
            for di, ri, ki in zip(d, rate, k, strict=True)
        ]
    )
    return float(np.min((d - sp)[moving])) if moving.any() else math.inf


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_ssm_person_walking_through_keeps_the_protective_distance(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cell = load_cell("compact")
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    y0 = 3.0
    x = rng.uniform(0.45, 0.9)
    z = rng.uniform(0.2, 0.5)
    t0 = rng.uniform(0.0, 10.0)
    person = constant_velocity("walker", [x, -y0, z], [x, y0, z], 0.15, t0, t0 + 2 * y0 / 1.6)
    params = SsmParams()
    safe = monitor_plan(plan, cell, [person], params)
    assert _dense_check(safe, cell, person, params) >= -1e-6
    # the path is unchanged: every safe configuration is the plan's at σ
    q, sigma = safe.configuration_at(safe.t)
    np.testing.assert_allclose(q, plan.evaluate(sigma)[0], atol=1e-12)
    from conebot import link4_pitch

    assert np.max(np.abs(link4_pitch(cell.arm, q))) <= 1e-9
    assert safe.delay_s >= 0 and np.all(np.diff(safe.sigma) >= 0)


def test_ssm_stops_for_a_person_in_the_path_and_resumes() -> None:
    cell = load_cell("compact")
    plan = plan_order(["vanilla"], cell)
    person = hand_over_station(cell, "vanilla")
    safe = monitor_plan(plan, cell, [person])
    kinds = [e.kind for e in safe.events]
    assert "stop" in kinds and "resume" in kinds
    stop = next(e for e in safe.events if e.kind == "stop")
    resume = next(e for e in safe.events if e.kind == "resume")
    assert resume.t_s > 6.0  # waits while the hand stays
    # while stopped the arm does not move at all
    held = (safe.t > stop.t_s) & (safe.t <= resume.t_s)  # after the tick that reaches 0
    assert np.ptp(safe.sigma[held]) < 1e-12
    assert safe.delay_s > 4.0
    assert safe.sigma[-1] == pytest.approx(plan.cycle_time_s)


def test_ssm_without_people_changes_nothing() -> None:
    cell = load_cell("compact")
    plan = plan_order(["mango"], cell)
    safe = monitor_plan(plan, cell, [])
    assert safe.events == () and abs(safe.delay_s) < 2 * SsmParams().tick_s


def test_ssm_params_are_validated() -> None:
    from conebot import ConfigError

    with pytest.raises(ConfigError, match=r"braking_factor = 1\.0 is invalid; allowed: > 1"):
        SsmParams(braking_factor=1.0)
    with pytest.raises(ConfigError, match="reaction_time_s = -1"):
        SsmParams(reaction_time_s=-1)
    with pytest.raises(ConfigError, match=r"ssm\.tick_s = 1e-07 is invalid; allowed: 0\.001\.\."):
        SsmParams(tick_s=1e-7)
    with pytest.raises(ConfigError, match=r"max_wait_s = inf is invalid"):
        SsmParams(max_wait_s=math.inf)


def test_protective_distance_formula() -> None:
    p = SsmParams(
        reaction_time_s=0.1, intrusion_m=0.2, sensor_uncertainty_m=0.05, robot_uncertainty_m=0.02
    )
    # v_h (T_r + T_s) + v_r T_r + B + C + Z_d + Z_r with T_s = r/β, v_r = r·v_b, B = v_r T_s / 2
    r, vb, beta = 0.5, 2.0, 4.0
    Ts, vr = r / beta, r * vb
    expect = 1.6 * (0.1 + Ts) + vr * 0.1 + vr * Ts / 2 + 0.2 + 0.05 + 0.02
    assert protective_distance(p, 1.0, r, vb, beta) == pytest.approx(expect)
    assert protective_distance(p, 0.3, r, vb, beta) == pytest.approx(expect + 0.4 * (0.1 + Ts))


def test_a_standing_arm_has_the_protective_distance_of_speed_zero() -> None:
    """Bug (issue 9): right after a move ended, the dwell took the next move's speed bound, so
    the logged S_p exceeded the separation and a 'slowdown' was logged with the arm at rest.
    S_p of a standing arm is v_h·T_r + C + Z_d + Z_r; events happen only while it moves."""
    cell = load_cell("compact")
    plan = plan_order(["vanilla"], cell)
    above = cell.station_tcp("vanilla") + np.array([0.0, 0.0, 0.6])
    hand = constant_velocity("hand", above, above, 0.08, 0.0, 60.0)  # near, never blocking
    params = cell.ssm
    safe = monitor_plan(plan, cell, [hand], params)
    k = plan.segment_index(safe.sigma)
    standing = np.array([plan.segments[i].kind == "dwell" for i in k]) | (safe.sigma == 0)
    standing &= np.isfinite(safe.separation_m)
    assert standing.sum() > 100  # the hand is there during the vanilla dwell
    expected = [
        protective_distance(params, d, 0.0, 0.0, math.inf) for d in safe.separation_m[standing]
    ]
    np.testing.assert_allclose(safe.protective_m[standing], expected, rtol=0, atol=1e-12)
    for e in safe.events:
        seg = plan.segments[int(plan.segment_index(e.plan_time_s))]
        assert seg.kind == "move", f"{e.kind} at plan time {e.plan_time_s} during {seg.label}"


def _independent_sp(
    params: SsmParams, d: float, rate: float, vb: float, beta: float, walker_speed: float
) -> float:
    """ISO/TS 15066's S_p written out again, v_h the larger of the model's and the walker's."""
    vh = params.human_speed_near_mps if d < params.near_distance_m else params.human_speed_mps
    vh = max(vh, walker_speed)
    ts = rate / beta if math.isfinite(beta) else 0.0
    vr = rate * vb
    return (
        vh * (params.reaction_time_s + ts)
        + vr * params.reaction_time_s
        + vr * ts / 2
        + params.intrusion_m
        + params.sensor_uncertainty_m
        + params.robot_uncertainty_m
    )


def _zero_motion_at_rate_zero(safe) -> None:  # type: ignore[no-untyped-def]
    """Between two ticks whose rate is 0 the arm does not move, except standing in a dwell."""
    plan = safe.plan
    for i in np.flatnonzero((safe.rate[:-1] == 0) & (safe.rate[1:] == 0)):
        seg = plan.segments[int(plan.segment_index(safe.sigma[i]))]
        if seg.move is not None:
            assert safe.sigma[i + 1] == safe.sigma[i], f"moved at rate 0 at t = {safe.t[i]:.3f} s"


def test_the_arm_does_not_move_while_the_monitor_says_stop() -> None:
    """Bug (issue 10): the first and last tick of a dwell advanced σ a full tick at rate 1, so
    a move started one tick at full pace right after the monitor had decided to stop (a person
    appears 0.1 m above the cone station mid-dwell; at 8.000 s the arm entered 'to vanilla'
    at separation 0.02 m)."""
    cell = load_cell("default")
    plan = plan_order(["vanilla"], cell)
    dwell = next(s for s in plan.segments if s.kind == "dwell" and s.origin == "cone")
    above = cell.station_tcp("cone") + np.array([0.0, 0.0, 0.1 + 0.06 + 0.1])
    t_in = dwell.start_s + dwell.duration_s / 2
    person = MovingSphere("person1", 0.1, np.array([t_in, t_in + 5.0]), np.array([above, above]))
    safe = monitor_plan(plan, cell, [person])
    during = (safe.t >= t_in) & (safe.t <= t_in + 5.0)
    cone_q = cell.station("cone").q
    q = safe.configuration_at(safe.t[during])[0]
    np.testing.assert_array_equal(q, np.broadcast_to(cone_q, q.shape))  # it never left
    assert safe.rate[during][1:].max() == 0.0
    _zero_motion_at_rate_zero(safe)
    assert any(e.kind == "stop" for e in safe.events)
    assert safe.delay_s == pytest.approx(4.0, abs=0.05)  # 5 s blocked, 1 s of it dwelling


@pytest.mark.parametrize("batch", range(4))
def test_a_hundred_walkers_up_to_2_5_mps_never_get_inside_s_p(batch: int) -> None:
    """Dense independent re-check over 100 seeded walkers (25 per batch) at 0.5–2.5 m/s, faster
    than the model's 1.6/2.0 m/s: separation ≥ S_p whenever the arm moves, and zero motion at
    rate 0 (bug, issue 10: walkers faster than the model broke the guarantee)."""
    import dataclasses

    from conebot.safety.ssm import _move_params

    cell = load_cell("compact")
    params = dataclasses.replace(cell.ssm, tick_s=0.01)
    plan = plan_order(["vanilla"], cell)
    starts, vb, beta = _move_params(plan, cell, params)
    rng = np.random.default_rng(1000 + batch)
    worst = math.inf
    for _ in range(25):
        speed = rng.uniform(0.5, 2.5)
        heading = rng.uniform(0, 2 * math.pi)
        through = np.array([rng.uniform(0.0, 0.5), rng.uniform(-0.4, 0.4), rng.uniform(0.1, 0.6)])
        u = np.array([math.cos(heading), math.sin(heading), 0.0])
        t0 = rng.uniform(-2.0, plan.cycle_time_s)
        half = 3.0 / speed  # 3 m either side of the closest point
        walker = constant_velocity(
            "w", through - 3 * u, through + 3 * u, rng.uniform(0.1, 0.2), t0, t0 + 2 * half
        )
        safe = monitor_plan(plan, cell, [walker], params)
        _zero_motion_at_rate_zero(safe)
        t = np.union1d(safe.t, 0.5 * (safe.t[1:] + safe.t[:-1]))
        q, sigma = safe.configuration_at(t)
        pairs = [p for p in make_pairs(cell, [walker]) if p.kind == "sphere"]
        d = pair_distances(cell, pairs, [walker], t, q).min(axis=1)
        rate = np.interp(t, safe.t, safe.rate)
        k = np.clip(np.searchsorted(starts, sigma, side="right") - 1, 0, len(starts) - 1)
        moving = (rate > 0) & np.isfinite(beta[k]) & (sigma > starts[k]) & walker.active(t)
        for i in np.flatnonzero(moving):
            sp = _independent_sp(params, d[i], rate[i], vb[k[i]], beta[k[i]], speed)
            worst = min(worst, d[i] - sp)
    assert worst >= -1e-6, f"separation {worst:.4g} m below S_p while moving"


def test_a_person_who_never_leaves_blocks_the_cycle_in_bounded_time(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Bug (issue 10): a person on the arm until t = 1e6 s made the monitor run forever.

    Bounded in work, not in wall-clock time: each call of the compiled loop runs TICK_BLOCK
    ticks, and the monitor may need no more calls than reach the cycle's end plus
    ``max_wait_s`` (then it must raise). A regression fails on the call after that instead of
    hanging; the partial plan's ticks stop there too.
    """
    import dataclasses

    from conebot import InfeasibleError
    from conebot.safety import ssm

    cell = load_cell("compact")
    plan = plan_order(["vanilla"], cell)
    params = dataclasses.replace(cell.ssm, max_wait_s=3.0)
    hand = hand_over_station(cell, "cone")
    stay = MovingSphere(
        "person1", 0.08, np.array([0.0, 1e6]), np.array([hand.points[1], hand.points[1]])
    )
    horizon_s = plan.cycle_time_s + params.max_wait_s  # σ ≤ cycle time, delay ≤ max_wait_s
    max_calls = math.ceil(horizon_s / (params.tick_s * ssm.TICK_BLOCK)) + 1
    calls = 0
    run = ssm._run

    def counted(*args: object) -> tuple[int, int]:
        nonlocal calls
        calls += 1
        assert calls <= max_calls, f"the monitor ran past {horizon_s:.1f} s of plan time"
        return run(*args)  # type: ignore[no-any-return]

    monkeypatch.setattr(ssm, "_run", counted)
    with pytest.raises(InfeasibleError, match=r"blocked by person1 since \d+\.\d+ s") as info:
        monitor_plan(plan, cell, [stay], params)
    partial = info.value.report
    assert partial.delay_s > 3.0 and partial.rate[-1] == 0.0
    assert partial.t[-1] <= horizon_s + params.tick_s


def test_the_live_tick_is_the_offline_rule() -> None:
    """SsmMonitor.step fed the same people, tick by tick, gives monitor_plan's timeline."""
    from conebot.safety.ssm import SsmMonitor

    cell = load_cell("default")
    plan = plan_order(["vanilla"], cell)
    person = hand_over_station(cell, "vanilla")
    safe = monitor_plan(plan, cell, [person])
    mon = SsmMonitor(plan, cell)
    sig, rate = [], []
    for t in safe.t:
        on = bool(person.active(t))
        tick = mon.step(
            float(t),
            [person.position(t)] if on else [],
            [person.radius] if on else [],
            [person.max_speed] if on else [],
            [person.name] if on else [],
        )
        sig.append(tick.sigma)
        rate.append(tick.rate)
    np.testing.assert_array_equal(sig, safe.sigma)
    np.testing.assert_array_equal(rate, safe.rate)
    assert tuple(mon.events) == safe.events and mon.done and len(safe.events) >= 2


def test_stale_people_data_brakes_the_arm_to_a_stop_within_the_braking_bound() -> None:
    """``stop=STALE``: the rate falls by β·tick each tick (β of that move, the same braking as
    for a person), reaches 0 within rate/β + one tick, and σ then stays put."""
    from conebot.safety.ssm import STALE, SsmMonitor, _move_params

    cell = load_cell("default")
    plan = plan_order(["vanilla"], cell)
    mon = SsmMonitor(plan, cell)
    dt, t = cell.ssm.tick_s, 0.0
    move = next(s for s in plan.segments if s.kind == "move")
    while mon.sigma < move.start_s + 0.5 * move.duration_s:  # full speed mid-move
        mon.step(t)
        t += dt
    assert mon.rate == 1.0
    beta = float(_move_params(plan, cell, cell.ssm)[2][0])
    rates = []
    for _ in range(int(1.0 / (beta * dt)) + 3):
        tick = mon.step(t, stop=STALE)
        t += dt
        assert tick.binding == STALE and math.isnan(tick.separation_m)
        rates.append(tick.new_rate)
    r = np.array([1.0, *rates])
    np.testing.assert_allclose(np.diff(r)[r[1:] > 0], -beta * dt, rtol=1e-12)
    assert r[-1] == 0.0 and np.argmax(r == 0) <= math.ceil(1.0 / (beta * dt))
    s0 = mon.sigma
    for _ in range(50):
        mon.step(t, stop=STALE)
        t += dt
    assert mon.sigma == s0 and [e.kind for e in mon.events] == ["slowdown", "stop"]
    assert mon.events[-1].obstacle == STALE
    tick = mon.step(t)  # fresh data and nobody there: it resumes
    assert tick.new_rate > 0 and mon.events[-1].kind == "resume"


def test_staleness_is_the_sensor_period_times_n() -> None:
    p = SsmParams(sensor_period_s=0.05, stale_periods=4)
    assert p.stale_after_s == pytest.approx(0.2)
    assert SsmParams().stale_after_s == pytest.approx(0.1)  # 30 Hz, 3 periods
    from conebot import ConfigError

    with pytest.raises(ConfigError, match=r"stale_periods = 0\.5 is invalid; allowed: 1\.\.100"):
        SsmParams(stale_periods=0.5)
