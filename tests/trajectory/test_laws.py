"""Minimum-time laws: the paper's worked example, limits held, durations equal ruckig's."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conebot import InputError
from conebot.trajectory import bang_bang, evaluate, jerk_limited, trapezoid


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


def test_bad_law_inputs() -> None:
    with pytest.raises(InputError, match="distance must be finite"):
        bang_bang(-1.0, 1.0)
    with pytest.raises(InputError, match="a_max must be > 0"):
        trapezoid(1.0, 1.0, 0.0)
    with pytest.raises(InputError, match="j_max must be > 0"):
        jerk_limited(1.0, 1.0, 1.0, math.nan)
    with pytest.raises(InputError, match="cannot both be inf"):
        jerk_limited(1.0, 1.0, math.inf, math.inf)


def _random_bounds(rng: np.random.Generator) -> tuple[float, float, float, float]:
    """A distance and bounds over many decades; every sixth of them with unbounded limits."""
    d, v, a, j = (10 ** rng.uniform(lo, hi) for lo, hi in ((-6, 2), (-2, 1.5), (-2, 2), (-2, 3)))
    kind = int(rng.integers(0, 6))
    v = math.inf if kind in (1, 4, 5) else v
    j = math.inf if kind in (2, 4) else j
    a = math.inf if kind in (3, 5) else a
    return d, v, a, j


def test_jerk_law_is_ruckig_on_20000_random_problems() -> None:
    """The closed form against ruckig (the oracle): duration and state at random instants."""
    from ruckig import InputParameter, Ruckig, Trajectory

    otg, inp, traj = Ruckig(1), InputParameter(1), Trajectory(1)
    inp.current_position = [0.0]
    rng = np.random.default_rng(20_000)
    worst = np.zeros(4)
    for _ in range(20_000):
        d, v, a, j = _random_bounds(rng)
        inp.target_position = [d]
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v], [a], [j]
        otg.calculate(inp, traj)
        prof = jerk_limited(d, v, a, j)
        T = traj.duration
        ts = rng.uniform(0.0, T, 3)
        pos, vel, acc, _ = evaluate(prof, ts)
        ref = np.array([traj.at_time(t) for t in ts])[:, :, 0]  # (3, [p, v, a])
        scale = np.array([d, d / T, d / T**2])  # natural units of the problem
        err = np.abs(np.stack([pos, vel, acc], axis=1) - ref) / scale
        worst = np.maximum(worst, [abs(prof.duration - T) / T, *err.max(axis=0)])
        assert prof.p[-1] == d and prof.v[-1] == 0.0 and prof.a[-1] == 0.0
        assert max(prof.v) <= v and max(map(abs, prof.a)) <= a  # never above a bound
    # measured: 6e-16, 1.3e-15, 8e-14, 4e-12 (the acceleration next to the phase switches)
    assert worst[0] < 1e-13 and worst[1] < 1e-12 and worst[2] < 1e-10 and worst[3] < 1e-8


def test_jerk_law_with_infinite_jerk_is_the_trapezoid_law() -> None:
    for d, v, a in ((math.pi / 2, 0.5, math.radians(20)), (0.37, math.inf, 1.9), (4.0, 0.3, 0.2)):
        got, ref = jerk_limited(d, v, a, math.inf), trapezoid(d, v, a)
        t = np.linspace(0, ref.duration, 501)
        for x, y in zip(evaluate(got, t)[:3], evaluate(ref, t)[:3], strict=True):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * max(1.0, d))
