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
