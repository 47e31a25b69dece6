"""Arm files: every field validated where it was written; unreadable files named."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from conebot import ConfigError, load_arm, seed_arm

EXAMPLE = Path(__file__).parents[2] / "examples" / "seed_arm.toml"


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
        ("d1_m = 1.0", "d1_m = nan", r"arm\.d1_m = nan is not a number"),
        (
            "acceleration_max_deg_s2 = 10.0",
            "acceleration_max_deg_s2 = 0.0",
            r"acceleration_max_deg_s2 = 0\.0 is invalid for joint 1 .*; allowed: .*finite and > 0",
        ),
        (
            "acceleration_max_deg_s2 = 10.0",
            "acceleration_max_deg_s2 = inf",
            r"acceleration_max_deg_s2 = inf is invalid for joint 1",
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
