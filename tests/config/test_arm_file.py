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
        ("a2_m = 1.0", "a2_m = -1.0", r"arm\.toml: arm\.a2_m = -1\.0 is invalid; allowed: \(0,"),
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
            r"acceleration_max_deg_s2 = 0\.0 is invalid for joint 1 .*; allowed: .*0\.001\.\.1e7",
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


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("acceleration_max_deg_s2 = -10", r"arm\.acceleration_max_deg_s2 = -10 is invalid"),
        ("acceleration_max_deg_s2 = 1e12", r"deg_s2 = 1000000000000\.0 is invalid for joint 1"),
        ("acceleration_max_deg_s2 = [10, 10, 10, 0]", r"invalid for joint 4 \(0\)"),
        ("acceleration_max_deg_s2 = 10\njerk_max_deg_s3 = 1e-300", r"jerk_max_deg_s3 = 1e-300"),
        ("acceleration_max_deg_s2 = 10\nvelocity_max_deg_s = -inf", r"velocity_max_deg_s = -inf"),
        ("acceleration_max_deg_s2 = 10\nposition_max_deg = 1e9", r"position_max_deg = 1000000000"),
        ("acceleration_max_deg_s2 = 10\nd1_m = 1e300", r"d1_m"),
    ],
)
def test_fields_are_reported_in_the_units_and_form_written(
    tmp_path: Path, line: str, match: str
) -> None:
    """Bug (issue 10): a field written in degrees was reported in radians without its name."""
    body = BASE.replace("acceleration_max_deg_s2 = 10.0", line)
    if "d1_m = 1e300" in line:
        body = body.replace("d1_m = 1.0\n", "")
    with pytest.raises(ConfigError, match=match):
        load_arm(write(tmp_path, body))


def test_the_extremes_of_the_ranges_plan_and_verify(tmp_path: Path) -> None:
    """Huge accelerations gave plans the verifier rejected; the range's ends must work."""
    from conebot import InfeasibleError, plan_order
    from conebot.config import load_cell

    src = (Path(__file__).parents[2] / "src/conebot/data/default.toml").read_text()
    for accel, ok in (("1e7", True), ("0.001", False)):
        p = tmp_path / f"a{accel}.toml"
        p.write_text(
            src.replace("acceleration_max_deg_s2 = 10.0", f"acceleration_max_deg_s2 = {accel}")
        )
        cell = load_cell(p)
        if ok:
            assert plan_order(["mango"], cell).verification.ok  # type: ignore[union-attr]
        else:
            with pytest.raises(InfeasibleError, match="over its max_cycle_s"):
                plan_order(["mango"], cell)
