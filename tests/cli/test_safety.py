"""conebot collide and order --ssm: reports, people flags, errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers import run


def test_collide_json_schema(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "collide", "mango", "--sphere=-1,0,1.6:1,0,1.6:0.3:5:15", "--json")
    d = json.loads(out)
    assert code == 0
    assert set(d) >= {
        "collision_free",
        "first_contact",
        "min_distance_m",
        "min_distance_t_s",
        "intervals",
    }
    assert d["collision_free"] is False
    fc = d["first_contact"]
    assert set(fc) == {"t_s", "link", "obstacle", "distance_m"} and fc["obstacle"] == "person1"
    assert all({"start_s", "end_s", "link", "obstacle"} <= set(i) for i in d["intervals"])
    assert d["min_distance_m"] < 0


def test_collide_static_only(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "collide", "vanilla", "--cell", "compact")
    assert code == 0 and "collision-free" in out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("collide", "mango", "--sphere=1,2,3"), "expected 5 fields"),
        (("collide", "mango", "--sphere=0,0,0:1,1,1:-0.1:0:1"), "R = -0.1 must be ≥ 0"),
        (("collide", "mango", "--track", "x.csv"), "--track needs --radius"),
        (("collide", "mango", "--radius", "0.2"), "--radius only applies with --track"),
        (("order", "mango", "--obstacle=0,0,0:1,1,1:0.1:0:1"), "--sphere/--track need --ssm"),
    ],
)
def test_bad_obstacle_specs_exit_2(
    capsys: pytest.CaptureFixture[str], args: tuple[str, ...], match: str
) -> None:
    code, _, err = run(capsys, *args)
    assert code == 2 and match in err


def test_bad_track_file_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    p = tmp_path / "track.csv"
    p.write_text("0,0,0,1\n0.2,0,0,1\n0.1,0,0,1\n")
    code, _, err = run(capsys, "collide", "mango", "--track", str(p), "--radius", "0.2")
    assert code == 2 and "track.csv:3: time 0.1 does not increase" in err


def test_order_with_ssm_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys,
        "order",
        "vanilla",
        "--cell",
        "compact",
        "--ssm",
        "--obstacle=0.45,-3,0.35:0.45,3,0.35:0.15:0:3.75",
        "--json",
    )
    d = json.loads(out)
    assert code == 0 and d["delay_s"] >= 0 and isinstance(d["events"], list)
    assert d["events"] and d["events"][0]["kind"] == "slowdown"
    assert d["min_margin_to_protective_m"] >= 0
