"""The [ssm] table's people-feed fields: the staleness is the tracker's period × N, and every
bad value is named with the file, the field, the value as written and what is allowed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conebot import ConfigError
from conebot.config import load_cell
from conebot.model.cell import SsmParams

COMPACT = Path(__file__).parents[2] / "src" / "conebot" / "data" / "compact.toml"


def _with(tmp_path: Path, table: str) -> Path:
    p = tmp_path / "c.toml"
    p.write_text(COMPACT.read_text().replace("[ssm]\n", "[ssm]\n" + table + "\n", 1))
    return p


def test_without_an_ssm_table_the_feed_is_30_hz_and_stale_after_3_periods() -> None:
    ssm = load_cell("compact").ssm
    assert ssm == SsmParams(sensing_range_m=3.0)  # the shipped cell states only its range
    assert ssm.sensor_period_s == 1 / 30 and ssm.stale_periods == 3
    assert ssm.stale_after_s == pytest.approx(0.1, abs=1e-15)


@pytest.mark.parametrize(
    ("table", "stale_after_s"),
    [
        ("sensor_period_s = 0.1", 0.3),  # a 10 Hz tracker: 3 of its periods, not 3 of 30 Hz
        ("sensor_period_s = 0.1\nstale_periods = 2", 0.2),
        ("sensor_period_s = 0.02\nstale_periods = 5.5", 0.11),
        ("stale_periods = 10", 1 / 3),
    ],
)
def test_the_staleness_is_the_sensor_period_times_n(
    tmp_path: Path, table: str, stale_after_s: float
) -> None:
    assert load_cell(str(_with(tmp_path, table))).ssm.stale_after_s == pytest.approx(
        stale_after_s, rel=1e-12
    )


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("sensor_period_s = 0", r"ssm\.sensor_period_s = 0 is invalid; allowed: 0\.001\.\.1$"),
        (
            "sensor_period_s = -0.1",
            r"ssm\.sensor_period_s = -0\.1 is invalid; allowed: 0\.001\.\.1$",
        ),
        ("sensor_period_s = 2", r"ssm\.sensor_period_s = 2 is invalid; allowed: 0\.001\.\.1$"),
        ("sensor_period_s = nan", r"ssm\.sensor_period_s = nan is not a number"),
        ("sensor_period_s = inf", r"ssm\.sensor_period_s = inf is "),
        ('sensor_period_s = "10 Hz"', r"ssm\.sensor_period_s = '10 Hz' is "),
        ("sensor_period_s = true", r"ssm\.sensor_period_s = True is "),
        ("stale_periods = 0.5", r"ssm\.stale_periods = 0\.5 is invalid; allowed: 1\.\.100$"),
        ("stale_periods = 101", r"ssm\.stale_periods = 101 is invalid; allowed: 1\.\.100$"),
        ("stale_period = 3", r"ssm: unknown field\(s\) stale_period; allowed: .*stale_periods"),
        (
            "sensor_rate_hz = 10",
            r"ssm: unknown field\(s\) sensor_rate_hz; allowed: .*sensor_period_s",
        ),
    ],
)
def test_every_bad_feed_field_is_named_with_the_file(
    tmp_path: Path, table: str, message: str
) -> None:
    path = _with(tmp_path, table)
    with pytest.raises(ConfigError, match=message) as err:
        load_cell(str(path))
    assert str(err.value).startswith(f"{path}: ssm"), str(err.value)
    assert "\n" not in str(err.value)


def test_the_sensing_range_and_entry_zones_are_read(tmp_path: Path) -> None:
    table = 'entry_zone = [{ name = "door", center_m = [1.5, 0.0, 1.0], size_m = [0.4, 1.0, 2.0] }]'
    ssm = load_cell(str(_with(tmp_path, table))).ssm
    assert ssm.sensing_range_m == 3.0
    (z,) = ssm.entry_zones
    assert (z.name, z.center, z.size) == ("door", (1.5, 0.0, 1.0), (0.4, 1.0, 2.0))
    np.testing.assert_array_equal(z.box().half, [0.2, 0.5, 1.0])


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("sensing_range_m = 0", "= 0 is invalid; allowed: 0.01..1000 or inf (not stated)"),
        ("sensing_range_m = -inf", "sensing_range_m = -inf"),
        ("sensing_range_m = nan", "sensing_range_m"),
        ('sensing_range_m = "far"', "not a number"),
        ("entry_zone = 3", "entry_zone must be an array of tables"),
        ("entry_zone = [{ center_m = [0, 0, 0] }]", "missing required field size_m"),
        ("entry_zone = [{ center_m = [0, 0, 0], size_m = [1, 0, 1] }]", "size_m = [1, 0, 1]"),
        ("entry_zone = [{ center_m = [0, 0], size_m = [1, 1, 1] }]", "center_m = [0, 0]"),
        ("entry_zone = [{ center_m = [0, 0, 0], size_m = [1, 1, 1], colour = 1 }]", "colour"),
    ],
)
def test_a_bad_range_or_zone_is_named_with_its_field(
    tmp_path: Path, table: str, message: str
) -> None:
    path = _with(tmp_path, table)
    if table.startswith("sensing"):  # the shipped cell's own range goes (no duplicate key)
        path.write_text(path.read_text().replace("sensing_range_m = 3.0\n", "", 1))
    with pytest.raises(ConfigError) as exc:
        load_cell(str(path))
    assert message in str(exc.value) and "ssm" in str(exc.value)
