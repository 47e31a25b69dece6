"""The arm as data: the seed values and constructor validation."""

from __future__ import annotations

import math

import pytest

from conebot import Arm, ConfigError, JointLimits, seed_arm


def test_seed_arm_values() -> None:
    a = seed_arm()
    assert (a.d1, a.a2, a.a3, a.a4) == (1.0, 1.0, 1.0, 1.0)
    assert a.gamma == math.pi / 4
    assert a.limits.acceleration == (math.radians(10),) * 4
    assert a.limits.velocity == (math.inf,) * 4 and a.limits.jerk == (math.inf,) * 4
    assert a.limits.position_min == (-math.pi,) * 4 and a.limits.position_max == (math.pi,) * 4


def test_constructor_validates() -> None:
    with pytest.raises(ConfigError, match=r"a4 = -0\.1 m"):
        Arm(d1=1, a2=1, a3=1, a4=-0.1, gamma=0.1)
    with pytest.raises(ConfigError, match="jerk of joint 2"):
        JointLimits((-1,) * 4, (1,) * 4, (1,) * 4, (1,) * 4, (1, -1, 1, 1))
