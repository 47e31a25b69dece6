"""Cell files: the shipped cells, and every error naming file, field, value and range."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from conebot import ConfigError, fk, link4_pitch
from conebot.config import default_cell, load_cell

COMPACT = Path(__file__).parents[2] / "src" / "conebot" / "data" / "compact.toml"


def test_default_cell_is_the_papers_figure_9() -> None:
    c = default_cell()
    assert c.menu == ("vanilla", "chocolate", "mango")
    expect = {
        "home": (0, 0, 0),
        "cone": (math.pi / 2, 0.2, 0.2),
        "vanilla": (0.4, 0.4, 0.4),
        "chocolate": (0.6, 0.6, 0.6),
        "mango": (0.8, 0.8, 0.8),
        "customer": (-math.pi / 2, 0, math.pi / 4),
    }
    for name, q3 in expect.items():
        q = c.station(name).q
        np.testing.assert_allclose(q[:3], q3, atol=1e-15)
        assert abs(float(link4_pitch(c.arm, q))) < 1e-15
    assert c.arm.limits.acceleration == (math.radians(10),) * 4
    assert c.max_cycle_s == 60.0


def test_compact_cell_stations_are_counter_positions() -> None:
    c = load_cell("compact")
    assert 0.25 <= c.arm.a2 <= 0.35 and c.cone_accel_max_mps2 is not None
    for st in c.stations.values():
        assert st.position is not None
        for q in st.options:  # every option reaches the position, level
            np.testing.assert_allclose(fk(c.arm, q)[:3, 3], st.position, atol=1e-12)
    assert all(math.isfinite(v) for v in c.arm.limits.velocity + c.arm.limits.jerk)


def edited(tmp_path: Path, old: str, new: str) -> Path:
    text = COMPACT.read_text()
    assert old in text, old
    p = tmp_path / "cell.toml"
    p.write_text(text.replace(old, new))
    return p


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        (
            "position_m = [0.37, 0.00, 0.30]",
            "position_m = [3.7, 0.0, 0.3]",
            r"stations\.chocolate\.position_m = \[3\.7, 0\.0, 0\.3\] is unreachable: .* by ",
        ),
        (
            "dwell_s = 1.5",
            "dwell_s = -1.5",
            r"stations\.cone\.dwell_s = -1\.5 is invalid; allowed: 0\.\.3600",
        ),
        ("dwell_s = 1.5", "dwell_s = nan", r"stations\.cone\.dwell_s = nan is not a number"),
        (
            "[stations.mango]",
            "[stations.Chocolate]\nposition_m = [0.3, 0.1, 0.3]\n[stations.mango]",
            r"duplicate station names 'chocolate' and 'Chocolate'",
        ),
        (
            'flavors = ["vanilla", "chocolate", "mango"]',
            'flavors = ["vanilla", "chocolate", "mango", "kiwi"]',
            r"menu flavor 'kiwi' has no \[stations\.kiwi\] table",
        ),
        (
            'flavors = ["vanilla", "chocolate", "mango"]',
            'flavors = ["vanilla", "Vanilla"]',
            r"menu\.flavors lists vanilla more than once",
        ),
        (
            "position_m = [0.30, 0.00, 0.42]",
            "q_deg = [0, 200, 0]",
            r"stations\.home\.q_deg: joint 2 = 200 deg is outside its limits \[-175, 175\]",
        ),
        (
            "position_m = [0.30, 0.00, 0.42]",
            "q_deg = [0, 0]",
            r"stations\.home\.q_deg = \[0, 0\] is invalid",
        ),
        (
            "position_m = [0.30, 0.00, 0.42]",
            "position_m = [0.3, 0.0, 0.42]\nq_deg = [0, 0, 0]",
            r"give exactly one of q_deg, q_rad .* or position_m",
        ),
        (
            "dwell_s = 2.0",
            'dwell_s = 2.0\nbranch = "sideways"',
            r"branch = 'sideways'; allowed: front-elbow-up",
        ),
        (
            "max_cycle_s = 27.0",
            "max_cycle_s = -1",
            r"cell\.max_cycle_s = -1 is invalid; allowed: \(0, 86400\]",
        ),
        (
            "cone_accel_max_mps2 = 2.5",
            "cone_accel_max_mps2 = 0",
            r"cone_accel_max_mps2 = 0 is invalid",
        ),
        ("a2_m = 0.30", "a2_m = 0", r"arm\.a2_m = 0 is invalid; allowed: \(0, 100\]"),
        (
            "[stations.customer]",
            "[stations.customer]\nspeed = 3",
            r"stations\.customer: unknown field\(s\) speed",
        ),
        (
            "[stations.home]\nposition_m = [0.30, 0.00, 0.42]\ndwell_s = 0.0\n",
            "",
            r"station 'home' has no \[stations\.home\] table",
        ),
    ],
)
def test_invalid_cells_name_file_field_value_and_range(
    tmp_path: Path, old: str, new: str, match: str
) -> None:
    path = edited(tmp_path, old, new)
    with pytest.raises(ConfigError, match=match) as info:
        load_cell(path)
    assert str(path) in str(info.value)


def test_station_too_close_to_a_singularity_is_rejected(tmp_path: Path) -> None:
    # elbow stretched: q3 = 90° + γ = 110°
    path = edited(tmp_path, "position_m = [0.30, 0.00, 0.42]", "q_deg = [0, 10, 110]")
    with pytest.raises(ConfigError, match=r"singularity margin [0-9.e+-]+ m is below .* 0\.03 m"):
        load_cell(path)


def test_unknown_cell_name_is_a_missing_file() -> None:
    with pytest.raises(
        ConfigError,
        match=r"^huge: file not found, and not a shipped cell "
        r"\(default, compact, counter\)$",
    ):
        load_cell("huge")


def test_a_cell_name_too_long_for_the_system_is_a_config_error() -> None:
    """Bug (found by tests/cli/test_fuzz.py): ``Path(name).exists()`` raised ENAMETOOLONG."""
    with pytest.raises(ConfigError, match=r"a{300}: cannot read \(File name too long\)"):
        load_cell("a" * 300)
