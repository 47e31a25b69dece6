"""The [driver] table: the shipped compact cell's servos, defaults, and every bad field named
with the file, the field, the value as written and what is allowed."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from conebot import ConfigError
from conebot.config import load_cell
from conebot.model.cell import DriverParams

COMPACT = Path(__file__).parents[2] / "src" / "conebot" / "data" / "compact.toml"


def test_the_compact_cell_names_its_servos() -> None:
    d = load_cell("compact").driver
    assert d.rate_hz == 100.0 and d.watchdog_s == 0.1 and d.baud == 1_000_000
    assert d.ids == (1, 2, 3, 4)
    assert d.models == ("XM540-W270",) * 3 + ("XM430-W350",)
    assert d.tracking_tolerance == (math.radians(5.0),) * 4
    assert d.station_tolerance == math.radians(0.5)
    assert d.direction == (1, 1, 1, 1) and d.gear == (1.0,) * 4 and d.zero_offset == (0.0,) * 4


def test_a_cell_without_a_driver_table_gets_the_defaults() -> None:
    assert load_cell("default").driver == DriverParams()


def _with(tmp_path: Path, table: str) -> Path:
    text = COMPACT.read_text().split("[driver]")[0] + "[driver]\n" + table + "\n"
    p = tmp_path / "c.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("rate_hz = 5", r"driver\.rate_hz = 5 is invalid; allowed: 10\.\.1000 \[Hz\]"),
        (
            "watchdog_s = 3.0",
            r"driver\.watchdog_s = 3\.0 is invalid; allowed: 0\.02\.\.2\.54 \[s\]",
        ),
        ("tracking_tolerance_deg = [1, 2, 3]", r"driver\.tracking_tolerance_deg = \[1, 2, 3\]"),
        (
            "tracking_tolerance_deg = 0",
            r"tracking_tolerance_deg = 0 is invalid; allowed: 4 numbers",
        ),
        ("baud = 4500000", r"driver\.baud = 4500000 is invalid; allowed: 9600, 57600, "),
        ("baud = true", r"driver\.baud = True is invalid"),
        ("ids = [1, 2, 2, 4]", r"driver\.ids = \[1, 2, 2, 4\] is invalid; allowed: 4 distinct"),
        ("ids = [1, 2, 3, 253]", r"driver\.ids = \[1, 2, 3, 253\] is invalid"),
        ('models = ["XM540-W270", "XM540-W270", "XM540-W270", "AX-12"]', r"models = \[.*'AX-12'\]"),
        (
            "direction = [1, 1, 0, 1]",
            r"driver\.direction = \[1, 1, 0, 1\] is invalid; allowed: 4 of",
        ),
        ("gear_ratio = [1, 1, 1, 0]", r"driver\.gear_ratio = \[1, 1, 1, 0\] is invalid"),
        ("lost_frames_max = 2.5", r"lost_frames_max = 2\.5 is invalid; allowed: an integer"),
        ("speed = 3", r"unknown field\(s\) speed; allowed: rate_hz"),
    ],
)
def test_every_bad_field_is_named_with_the_file(tmp_path: Path, table: str, message: str) -> None:
    path = _with(tmp_path, table)
    with pytest.raises(ConfigError, match=message) as err:
        load_cell(str(path))
    assert str(path) in str(err.value) or "c.toml" in str(err.value)
