"""Time laws and synchronized moves: exact durations, ruckig as oracle, limits by hypothesis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conebot import Arm, InputError, link4_pitch
from conebot.arm import JointLimits
from conebot.paper import (
    paper_deceleration_listing,
    paper_deceleration_text,
    paper_joint4_peak_accel,
    paper_move,
)
from conebot.trajectory import bang_bang, evaluate, jerk_limited, plan_move, trapezoid
from conebot.trajectory.move import MIN_MOTION_RAD


def ruckig_duration(d: float, v: float, a: float, j: float) -> float:
    from ruckig import InputParameter, Ruckig, Trajectory

    inp = InputParameter(1)
    inp.current_position, inp.target_position = [0.0], [d]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
    traj = Trajectory(1)
    Ruckig(1).calculate(inp, traj)
    return float(traj.duration)


def test_paper_worked_example() -> None:
    p = bang_bang(math.pi / 2, math.radians(20))
    assert p.t[1] == pytest.approx(2.1213, abs=5e-5)
    assert p.duration == pytest.approx(4.2426, abs=5e-5)
    pos, vel, _, _ = evaluate(p, [0.0, p.t[1], p.duration])
    np.testing.assert_allclose(pos, [0, math.pi / 4, math.pi / 2], atol=1e-15)
    np.testing.assert_allclose(vel[[0, 2]], 0, atol=1e-15)


def test_paper_deceleration_typo() -> None:
    alpha, ts = math.radians(20), 2.1213203435596424
    # the listing's law is continuous with the acceleration phase at t_s and ends at π/2
    assert paper_deceleration_listing(ts, alpha, ts) == pytest.approx(0.5 * alpha * ts**2)
    assert paper_deceleration_listing(2 * ts, alpha, ts) == pytest.approx(math.pi / 2)
    # the text's "2αt_s t²" is not
    assert abs(paper_deceleration_text(2 * ts, alpha, ts) - math.pi / 2) > 1.0


def test_profile_evaluation_matches_integration() -> None:
    p = jerk_limited(1.3, 0.9, 2.0, 7.0)
    t = np.linspace(0, p.duration, 200001)
    pos, vel, acc, jerk = evaluate(p, t)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(pos, dt)[1:-1], vel[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(vel, dt)[1:-1], acc[1:-1], atol=1e-4)
    assert pos[-1] == pytest.approx(1.3, abs=1e-12) and abs(vel[-1]) < 1e-12
    assert np.max(np.abs(jerk)) <= 7.0 + 1e-9


@given(
    d=st.floats(1e-4, 10.0),
    v=st.floats(0.05, 5.0),
    a=st.floats(0.05, 10.0),
    j=st.floats(0.1, 100.0),
)
@settings(max_examples=300, deadline=None)
def test_laws_hold_their_limits_and_match_ruckig(d: float, v: float, a: float, j: float) -> None:
    for prof, bounds, ref in (
        (bang_bang(d, a), (math.inf, a, math.inf), ruckig_duration(d, math.inf, a, math.inf)),
        (trapezoid(d, v, a), (v, a, math.inf), ruckig_duration(d, v, a, math.inf)),
        (jerk_limited(d, v, a, j), (v, a, j), ruckig_duration(d, v, a, j)),
    ):
        assert prof.duration == pytest.approx(ref, rel=1e-9, abs=1e-12)
        t = np.union1d(np.linspace(0, prof.duration, 2001), prof.t)
        pos, vel, acc, jerk = evaluate(prof, t)
        assert not np.any(np.isnan(pos))
        assert np.all(np.diff(pos) >= -1e-12)  # rest-to-rest, monotone
        assert np.max(np.abs(vel)) <= bounds[0] * (1 + 1e-9)
        assert np.max(np.abs(acc)) <= bounds[1] * (1 + 1e-9)
        assert np.max(np.abs(jerk)) <= bounds[2] * (1 + 1e-9)
        assert pos[-1] == pytest.approx(d, rel=1e-9, abs=1e-12)


def test_bang_bang_is_ruckig_with_infinite_jerk() -> None:
    for d, a in ((math.pi / 2, math.radians(20)), (0.37, 1.9), (4.0, 0.2)):
        assert bang_bang(d, a).duration == pytest.approx(
            ruckig_duration(d, math.inf, a, math.inf), rel=1e-12
        )
        assert jerk_limited(d, math.inf, a, math.inf).duration == pytest.approx(
            bang_bang(d, a).duration, rel=1e-12
        )


@given(
    qa=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    qb=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    law=st.sampled_from(["bang-bang", "trapezoid", "jerk"]),
)
@settings(max_examples=200, deadline=None)
def test_synchronized_move_keeps_level_and_every_joint_limit(
    qa: list[float], qb: list[float], law: str
) -> None:
    arm = Arm(d1=0.4, a2=0.7, a3=0.45, a4=0.2, gamma=0.3,
              limits=JointLimits((-4,) * 4, (4,) * 4, (1.0, 1.5, 2.0, 0.8), (2.0, 3.0, 1.0, 1.5),
                                 (10, 20, 15, 5)))  # fmt: skip
    from conebot import level_configuration

    a, b = level_configuration(arm, qa), level_configuration(arm, qb)
    m = plan_move(a, b, arm.limits, law)  # type: ignore[arg-type]
    t = np.union1d(np.linspace(0, m.duration, 1001), m.profile.t)
    q, qd, qdd, qddd = m.evaluate(t)
    assert np.max(np.abs(link4_pitch(arm, q))) < 1e-12
    np.testing.assert_allclose(q[-1], b, atol=1e-12)
    lim = arm.limits
    bounds = {"bang-bang": (False, False), "trapezoid": (True, False), "jerk": (True, True)}[law]
    assert np.all(np.max(np.abs(qdd), axis=0) <= np.array(lim.acceleration) * (1 + 1e-9))
    if bounds[0]:
        assert np.all(np.max(np.abs(qd), axis=0) <= np.array(lim.velocity) * (1 + 1e-9))
    if bounds[1]:
        assert np.all(np.max(np.abs(qddd), axis=0) <= np.array(lim.jerk) * (1 + 1e-9))
    if np.max(np.abs(b - a)) <= MIN_MOTION_RAD:  # round-off-sized moves take no time
        assert m.duration == 0.0
    elif law == "bang-bang":  # T = max_j 2·√(|Δq_j| / a_j), joint 4 included
        T = max(2 * math.sqrt(abs(d) / aj) for d, aj in zip(b - a, lim.acceleration, strict=True))
        assert m.duration == pytest.approx(T, rel=1e-9, abs=1e-12)


def test_paper_unsynchronized_planning_breaks_joint_4() -> None:
    alpha = math.radians(10)
    cone, mango = [math.pi / 2, 0.2, 0.2], [0.8, 0.8, 0.8]
    # each joint on its own law: q4 = const − q2 − q3 accelerates at 2α
    assert paper_joint4_peak_accel(cone, mango, alpha) == pytest.approx(2 * alpha)
    # and the stacked samples are all shown on joint 3's time axis
    t, traj = paper_move([0, 0, 0], cone, alpha, 20)
    assert traj[0, -1] == pytest.approx(math.pi / 2)  # q1 arrives...
    assert t[-1] == pytest.approx(2 * math.sqrt(0.2 / alpha))  # ...at q3's end time
    assert t[-1] < 2 * math.sqrt((math.pi / 2) / alpha) / 2  # less than half what q1 needs


def test_bad_law_inputs() -> None:
    with pytest.raises(InputError, match="distance must be finite"):
        bang_bang(-1.0, 1.0)
    with pytest.raises(InputError, match="a_max must be > 0"):
        trapezoid(1.0, 1.0, 0.0)
