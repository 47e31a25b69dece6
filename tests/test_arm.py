"""The arm model and its TOML file: values, and every validation error."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from conebot import Arm, ConfigError, JointLimits, load_arm, seed_arm

EXAMPLE = Path(__file__).parent.parent / "examples" / "seed_arm.toml"


def test_seed_arm_values() -> None:
    a = seed_arm()
    assert (a.d1, a.a2, a.a3, a.a4) == (1.0, 1.0, 1.0, 1.0)
    assert a.gamma == math.pi / 4
    assert a.limits.acceleration == (math.radians(10),) * 4
    assert a.limits.velocity == (math.inf,) * 4 and a.limits.jerk == (math.inf,) * 4
    assert a.limits.position_min == (-math.pi,) * 4 and a.limits.position_max == (math.pi,) * 4


def test_example_file_is_the_seed_arm() -> None:
    assert load_arm(EXAMPLE) == seed_arm()


def write(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "arm.toml"
    p.write_text(body)
    return p


BASE = """[arm]
d1_m = 1.0
a2_m = 1.0
a3_m = 1.0
a4_m = 1.0
gamma_deg = 45.0
acceleration_max_deg_s2 = 10.0
"""


def test_per_joint_lists_and_defaults(tmp_path: Path) -> None:
    a = load_arm(write(tmp_path, BASE + "velocity_max_deg_s = [90, 90, 120, 180]\n"))
    assert a.limits.velocity == tuple(math.radians(v) for v in (90, 90, 120, 180))
    assert a.limits.position_max == (math.pi,) * 4


@pytest.mark.parametrize(
    ("replace", "with_", "match"),
    [
        ("a2_m = 1.0", "a2_m = -1.0", r"arm\.toml: arm: a2 = -1\.0 m is invalid; allowed: > 0"),
        ("a3_m = 1.0", 'a3_m = "long"', r"arm\.a3_m = 'long' is not a number"),
        (
            "gamma_deg = 45.0",
            "gamma_deg = 200.0",
            r"gamma_deg = 200\.0 is invalid; allowed: \(-180, 180\)",
        ),
        ("d1_m = 1.0", "d1_m = nan", r"d1 = nan m is invalid"),
        (
            "acceleration_max_deg_s2 = 10.0",
            "acceleration_max_deg_s2 = 0.0",
            r"acceleration of joint 1 = 0\.0 is invalid; allowed: finite and > 0",
        ),
        (
            "acceleration_max_deg_s2 = 10.0",
            "acceleration_max_deg_s2 = inf",
            r"acceleration of joint 1 = inf is invalid",
        ),
        (
            "acceleration_max_deg_s2 = 10.0",
            "acceleration_max_deg_s2 = [1, 2]",
            r"acceleration_max_deg_s2 = \[1, 2\] is invalid; allowed: one number or 4",
        ),
        ("d1_m = 1.0", "d1_m = 1.0\nwrist_m = 3", r"unknown field\(s\) wrist_m"),
        ("d1_m = 1.0\n", "", r"missing required field\(s\) d1_m"),
        (
            "gamma_deg = 45.0",
            "gamma_deg = 45.0\nposition_min_deg = 10\nposition_max_deg = 0",
            r"position_min of joint 1 .* must be below position_max",
        ),
    ],
)
def test_invalid_fields_name_file_field_value_and_range(
    tmp_path: Path, replace: str, with_: str, match: str
) -> None:
    assert replace in BASE
    with pytest.raises(ConfigError, match=match):
        load_arm(write(tmp_path, BASE.replace(replace, with_)))


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="file not found"):
        load_arm(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_arm(write(tmp_path, "[arm\nd1_m = "))
    with pytest.raises(ConfigError, match=r"no \[arm\] table"):
        load_arm(write(tmp_path, "[robot]\n"))
    with pytest.raises(ConfigError, match="is a directory"):
        load_arm(tmp_path)


def test_constructor_validates() -> None:
    with pytest.raises(ConfigError, match=r"a4 = -0\.1 m"):
        Arm(d1=1, a2=1, a3=1, a4=-0.1, gamma=0.1)
    with pytest.raises(ConfigError, match="jerk of joint 2"):
        JointLimits((-1,) * 4, (1,) * 4, (1,) * 4, (1,) * 4, (1, -1, 1, 1))
