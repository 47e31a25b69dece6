"""Speed-and-separation monitoring: the protective distance held, stops and resumption."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.planning.cell import Cell, SsmParams
from conebot.planning.planner import plan_order
from conebot.safety.contacts import make_pairs, pair_distances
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

    with pytest.raises(ConfigError, match=r"braking_factor = 1\.0 must be > 1"):
        SsmParams(braking_factor=1.0)
    with pytest.raises(ConfigError, match="reaction_time_s = -1"):
        SsmParams(reaction_time_s=-1)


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
    expected = [protective_distance(params, d, 0.0, 0.0, math.inf) for d in
                safe.separation_m[standing]]  # fmt: skip
    np.testing.assert_allclose(safe.protective_m[standing], expected, rtol=0, atol=1e-12)
    for e in safe.events:
        seg = plan.segments[int(plan.segment_index(e.plan_time_s))]
        assert seg.kind == "move", f"{e.kind} at plan time {e.plan_time_s} during {seg.label}"
