"""The error root: typed fields build the message; every error is a ConebotError."""

from __future__ import annotations

import pytest

import conebot
from conebot.errors import (
    ConebotError,
    ConfigError,
    InfeasibleError,
    InputError,
    OrderError,
    UnreachableError,
)


def test_invalid_builds_its_message_from_typed_fields() -> None:
    err = ConfigError.invalid("dwell_s", -1.5, "finite and ≥ 0 [s]", "c.toml: stations.cone")
    assert str(err) == (
        "c.toml: stations.cone.dwell_s = -1.5 is invalid; allowed: finite and ≥ 0 [s]"
    )
    assert (err.where, err.name, err.value, err.allowed) == (
        "c.toml: stations.cone",
        "dwell_s",
        -1.5,
        "finite and ≥ 0 [s]",
    )
    why = InputError.invalid("T0", "abc", "a finite number", why="not a number")
    assert str(why) == "T0 = 'abc' is not a number; allowed: a finite number"


def test_unreachable_error_keeps_its_numbers() -> None:
    with pytest.raises(UnreachableError) as info:
        conebot.ik(conebot.seed_arm(), [5.0, 0.0, 1.0])
    e = info.value
    assert e.target == (5.0, 0.0, 1.0) and e.excess_m == pytest.approx(5.0 - 1.0 - 2.0)
    assert e.wrist_range_m == (0.0, 2.0) and "by 2 m" in str(e)


def test_every_error_is_a_conebot_error_and_value_errors_are_value_errors() -> None:
    for cls in (InputError, ConfigError, OrderError):
        assert issubclass(cls, ConebotError) and issubclass(cls, ValueError)
    assert issubclass(UnreachableError, ConebotError) and issubclass(InfeasibleError, ConebotError)
    assert not hasattr(conebot, "JointLimitError")  # issue 9: it was never raised; removed
    assert InfeasibleError("x").report is None
