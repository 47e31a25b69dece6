"""Synchronized straight moves keep the cone level and every joint limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conebot import Arm, link4_pitch
from conebot.model.arm import JointLimits
from conebot.trajectory import plan_move
from conebot.trajectory.move import MIN_MOTION_RAD


@given(
    qa=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    qb=st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    law=st.sampled_from(["bang-bang", "trapezoid", "jerk"]),
)
@settings(max_examples=200, deadline=None)
def test_synchronized_move_keeps_level_and_every_joint_limit(
    qa: list[float], qb: list[float], law: str
) -> None:
    arm = Arm(
        d1=0.4,
        a2=0.7,
        a3=0.45,
        a4=0.2,
        gamma=0.3,
        limits=JointLimits(
            (-4,) * 4, (4,) * 4, (1.0, 1.5, 2.0, 0.8), (2.0, 3.0, 1.0, 1.5), (10, 20, 15, 5)
        ),
    )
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
