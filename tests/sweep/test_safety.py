"""The safety sweep: seeded scenarios on the compact cell keep separation ≥ S_p while moving,
re-checked densely and independently; the people model keeps its documented distributions.

``CONEBOT_SWEEP_SCENARIOS`` sets how many scenarios the big test runs (default 2000, the count
the issue asks: ~20 s on two processes here, ~15 ms a scenario with the compiled SSM tick).
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from conebot import frames
from conebot.collision.speeds import robot_speed_bound
from conebot.model.shapes import MovingSphere
from conebot.planning import Cell, Plan
from conebot.sweep import PeopleModel, draw_people, process_runner, run_scenario, safety_sweep
from conebot.sweep.crowd import Person
from conebot.sweep.safety import summarize
from conebot.sweep.scenario import VIOLATION_TOL_M, ScenarioResult, check_scenario
from tests.oracles import coal_at, coal_capsule, coal_distance, law_speed_bracket

N_SCENARIOS = int(os.environ.get("CONEBOT_SWEEP_SCENARIOS", "2000"))
K = 4
DENSE_DT_S = 1e-3


def _segment_point(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> np.ndarray:
    """|p − closest point of segment ab| for (..., 3) arrays (written here, not conebot's)."""
    ab = b - a
    L2 = np.sum(ab * ab, axis=-1)
    s = np.clip(np.sum((p - a) * ab, axis=-1) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.linalg.norm(p - (a + s[..., None] * ab), axis=-1)


def _capsules(cell: Cell, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Link segments from the frame origins (links 1..4, then the cone as a point)."""
    o = frames(cell.arm, q)[..., :3, 3]  # (N, 5, 3): base, frames 1..4
    a = np.concatenate([o[:, :4], o[:, 4:5]], axis=1)
    b = np.concatenate([o[:, 1:5], o[:, 4:5]], axis=1)
    r = np.array([*cell.geometry.link_radius, cell.geometry.cone_radius])
    return a, b, r


def _distance(cell: Cell, q: np.ndarray, s: MovingSphere, t: np.ndarray) -> np.ndarray:
    a, b, r = _capsules(cell, q)
    c = s.position(t)[:, None, :]
    d = (_segment_point(a, b, c) - r - s.radius).min(axis=1)
    return np.where(s.active(t), d, np.inf)


def _beta(plan: Plan, cell: Cell) -> np.ndarray:
    """Braking rate per segment, from the SSM's documented rule (factor − 1)·a_s / ṡ_peak, with
    ṡ_peak the upper end of a bracket from samples: a β no larger than the monitor's, so this
    re-check is the more conservative one (the law's breakpoints alone, as this test once
    read them, miss a peak inside a jerk piece: issue 26)."""
    out = []
    for seg in plan.segments:
        if seg.move is None:
            out.append(np.inf)
            continue
        d = np.abs(seg.move.delta)
        a_s = min(a / x for a, x in zip(cell.arm.limits.acceleration, d, strict=True) if x > 0)
        out.append((cell.ssm.braking_factor - 1) * a_s / law_speed_bracket(seg.move.profile)[1])
    return np.array(out)


def _dense_margin(cell: Cell, plan: Plan, people: list[Person], safe) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """min over dense moving instants and people of (true distance − S_p), written from
    ISO/TS 15066: S_p = v_h(T_r + T_s) + v_r·T_r + B + C + Z_d + Z_r; and its time."""
    p = cell.ssm
    t = np.arange(0.0, safe.t[-1], DENSE_DT_S)
    sigma = np.interp(t, safe.t, safe.sigma)
    i = np.clip(np.searchsorted(safe.t, t, side="right") - 1, 0, len(safe.t) - 2)
    r = np.maximum(safe.rate[i], safe.rate[i + 1])  # the larger end: S_p grows with the rate
    q, qd = plan.evaluate(sigma)[:2]
    moving = (r > 0) & (np.abs(qd).max(axis=1) > 0)
    starts, vb_all = robot_speed_bound(cell, plan)
    k = np.clip(np.searchsorted(starts, sigma, side="right") - 1, 0, len(starts) - 1)
    vb, beta = vb_all[k], _beta(plan, cell)[k]
    worst, when = math.inf, math.nan
    for person in people:
        d_true = _distance(cell, q, person.true, t)
        d_meas = _distance(cell, q, person.measured, t)
        model = np.where(d_meas < p.near_distance_m, p.human_speed_near_mps, p.human_speed_mps)
        vh = np.maximum(model, person.measured.max_speed + p.speed_uncertainty_mps)
        Ts = r / beta
        vr = r * vb
        sp = (
            vh * (p.reaction_time_s + Ts)
            + vr * p.reaction_time_s
            + vr * Ts / 2
            + p.intrusion_m
            + p.sensor_uncertainty_m
            + p.robot_uncertainty_m
        )
        gap = np.where(moving & np.isfinite(d_meas), d_true - sp, np.inf)
        j = int(np.argmin(gap))
        if gap[j] < worst:
            worst, when = float(gap[j]), float(t[j])
    return worst, when


@pytest.fixture(scope="module")
def big(compact: Cell, plans: list[Plan]):  # type: ignore[no-untyped-def]
    runner = process_runner(2)
    try:
        return safety_sweep(compact, plans, N_SCENARIOS, K, seed=2026, runner=runner)
    finally:
        runner.shutdown()


def test_no_scenario_gets_inside_s_p_while_the_arm_moves(big) -> None:  # type: ignore[no-untyped-def]
    done = big.done
    assert len(done) == N_SCENARIOS
    assert [r.index for r in done if r.violation] == []
    assert all(r.contacts_moving == 0 for r in done)
    # the monitor's own invariant against what it was given
    assert min(r.min_monitor_margin_m for r in done) >= -VIOLATION_TOL_M
    # the sweep exercises the monitor: people come close and the arm stops for them
    assert sum(r.stops > 0 for r in done) >= N_SCENARIOS // 4
    assert min(r.min_margin_m for r in done) < 0.2
    s = summarize(done)
    assert s["orders_per_hour_with_people"] < s["orders_per_hour_without_people"]


def test_a_dense_independent_recheck_of_a_sample(compact: Cell, plans: list[Plan], big) -> None:  # type: ignore[no-untyped-def]
    import numpy.random as npr

    coal = pytest.importorskip("coal")
    del coal
    closest = sorted(big.done, key=lambda r: r.min_margin_m)[:2]  # the hardest cases
    others = np.random.default_rng(9).choice(len(big.done), min(6, len(big.done)), replace=False)
    for r in closest + [big.done[int(i)] for i in others]:  # and a seeded random sample
        plan = plans[r.index % len(plans)]
        seed = npr.SeedSequence(2026).spawn(r.index + 1)[r.index]
        again, people, safe = run_scenario(compact, plan, seed, K, r.index)
        assert again == r  # a replay from (seed, index) alone gives the same row
        worst, when = _dense_margin(compact, plan, people, safe)
        assert worst >= -VIOLATION_TOL_M, f"scenario {r.index}: {worst} m at {when} s"
        # coal agrees with the hand-written distance at the tightest instant
        q = safe.configuration_at(np.array([when]))[0]
        a, b, rad = _capsules(compact, q)
        for person in people:
            if not person.true.active(when):
                continue
            c = person.true.position(when)
            ours = (_segment_point(a[0], b[0], c) - rad - person.true.radius).min()
            sphere = __import__("coal").Sphere(person.true.radius)
            theirs = min(
                coal_distance(*coal_capsule(a[0, j], b[0, j], rad[j]), sphere, coal_at(c))
                if j < 4
                else coal_distance(
                    __import__("coal").Sphere(rad[4]), coal_at(a[0, 4]), sphere, coal_at(c)
                )
                for j in range(5)
            )
            assert ours == pytest.approx(theirs, abs=1e-7)


def test_a_wrong_sensor_is_caught_as_a_violation(compact: Cell, plans: list[Plan]) -> None:
    """The check can fail: a person walks through the arm while the monitor is shown a
    track 3 m away; the arm does not stop and the sweep's check reports it."""
    from conebot.safety import constant_velocity, monitor_plan

    plan = plans[0]
    p0 = compact.station_tcp("mango")
    true = constant_velocity("p", p0 + [0.0, -1.5, 0.0], p0 + [0.0, 1.5, 0.0], 0.15, 0.0, 4.0)
    far = MovingSphere("p", 0.15, true.times, true.points + [3.0, 0.0, 0.0])
    person = Person(true, far, 0.05, 0.0, "mango")
    safe = monitor_plan(plan, compact, [far])
    c = check_scenario(safe, compact, [person], compact.ssm)
    assert c["min_margin_m"] < -0.1
    assert c["min_monitor_margin_m"] > 0


def test_people_keep_their_distributions(compact: Cell) -> None:
    rng = np.random.default_rng(5)
    m = PeopleModel()
    people = [p for _ in range(60) for p in draw_people(rng, compact, 20.0, 5)]
    stations = {p.station for p in people}
    assert stations == set(compact.stations) - {"home"}
    for p in people:
        tr = p.true
        v = np.linalg.norm(np.diff(tr.points, axis=0), axis=1) / np.diff(tr.times)
        assert v.max() <= m.approach_speed_mps[1] + 1e-9  # ISO 13855: 2.0 m/s near the arm
        assert v[0] <= m.walk_speed_mps[1] + 1e-9  # walking: at most 1.6 m/s
        assert m.radius_m[0] <= tr.radius <= m.radius_m[1]
        assert m.latency_s[0] <= p.latency_s <= m.latency_s[1]
        # the pause: two equal points, the stop near its station's TCP, then leaving
        stop = tr.points[np.argmin(v)]
        tcp = compact.station_tcp(p.station)
        off = math.hypot(stop[0] - tcp[0], stop[1] - tcp[1])
        assert m.stop_offset_m[0] - 1e-9 <= off <= m.stop_offset_m[1] + 1e-9
        ring = compact.arm.a2 + compact.arm.a3 + compact.arm.a4 + m.entry_margin_m
        assert math.hypot(*tr.points[-1][:2]) == pytest.approx(ring)
        # the measured sphere always contains the true one (so S_p to it holds for the person)
        t = np.linspace(tr.t_first, tr.t_last, 400)
        gap = np.linalg.norm(p.measured.position(t) - tr.position(t), axis=1)
        assert np.all(gap + tr.radius <= p.measured.radius + 1e-12)
        assert np.all(p.measured.active(t))


def test_the_summary_by_hand() -> None:
    def row(i: int, planned: float, cycle: float, stops: int, margin: float) -> ScenarioResult:
        return ScenarioResult(
            i,
            "mango",
            1,
            planned,
            cycle,
            cycle - planned,
            stops,
            stops,
            0.0,
            0,
            False,
            margin,
            margin,
            margin,
            0,
            0,
            (),
        )

    s = summarize([row(0, 20.0, 25.0, 1, 0.3), row(1, 20.0, 35.0, 3, 0.1)])
    assert s["orders_per_hour_without_people"] == pytest.approx(3600 * 2 / 40)
    assert s["orders_per_hour_with_people"] == pytest.approx(3600 * 2 / 60)
    assert s["delay_s"]["max"] == 15.0 and s["delay_s"]["p50"] == 10.0
    assert s["stops_per_cycle"]["mean"] == 2.0 and s["min_margin_m"] == 0.1
    assert s["violations"] == []
    bad = row(2, 20.0, 20.0, 0, -0.01)
    assert bad.violation and summarize([bad])["violations"] == [2]


def test_bad_counts_are_refused(compact: Cell, plans: list[Plan]) -> None:
    from conebot.errors import InputError

    with pytest.raises(InputError, match="scenarios = 0"):
        safety_sweep(compact, plans, 0, 1)
    with pytest.raises(InputError, match="people = -1"):
        safety_sweep(compact, plans, 3, -1)
    with pytest.raises(InputError, match="orders"):
        safety_sweep(compact, [], 3, 1)


def test_people_enter_outside_the_largest_protective_distance(compact: Cell) -> None:
    """ISO 13855: a person is first seen outside S_p. By hand from the model's fields."""
    from conebot.sweep.crowd import entry_radius

    m = PeopleModel()
    reach = compact.arm.a2 + compact.arm.a3 + compact.arm.a4
    slack = 0.05 + 0.2 + 0.03 + 2.0 * 0.1 + 0.01  # link 1 radius, person, noise, latency, tick
    assert entry_radius(compact, m, 3.0, 0.01) == pytest.approx(reach + 3.0 + slack)
    assert entry_radius(compact, m, 0.1, 0.01) == pytest.approx(reach + m.entry_margin_m)


def test_stop_episodes_merge_a_creeping_arm_s_stops() -> None:
    from conebot.safety.safe_plan import SafePlan, SsmEvent

    def ev(kind: str, t: float) -> SsmEvent:
        return SsmEvent(kind, t, 0.0, 0.3, 0.3, "p")  # type: ignore[arg-type]

    log = [
        ev("slowdown", 1.0),
        ev("stop", 2.0),
        ev("resume", 3.0),
        ev("stop", 3.2),
        ev("resume", 3.3),
        ev("stop", 3.9),
        ev("resume", 5.0),
        ev("stop", 6.0),
        ev("resume", 6.5),
        ev("full-speed", 7.0),
    ]
    empty = np.zeros(1)
    safe = SafePlan(None, empty, empty, empty, empty, empty, tuple(log), 8.0, 1.0)  # type: ignore[arg-type]
    assert [e.t_s for e in safe.stop_episodes()] == [2.0, 6.0]  # 3.2, 3.9 continue the first
    assert [e.t_s for e in safe.stop_episodes(0.5)] == [2.0, 3.9, 6.0]  # 0.6 s after 3.3
    assert [e.t_s for e in safe.stop_episodes(0.1)] == [2.0, 3.2, 3.9, 6.0]
