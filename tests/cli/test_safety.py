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


def test_order_ssm_reports_the_cells_own_tick(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """Bug (issue 9): the report said 'tick 5 ms' whatever the cell's [ssm] tick_s was."""
    src = (Path(__file__).parents[2] / "src/conebot/data/compact.toml").read_text()
    p = tmp_path / "fast.toml"
    p.write_text(src.replace("[ssm]\n", "[ssm]\ntick_s = 0.002\n", 1))
    code, out, _ = run(capsys, "order", "vanilla", "--cell", str(p), "--ssm")
    assert code == 0 and "tick 2 ms" in out


@pytest.mark.parametrize("command", ["collide", "order"])
def test_a_sphere_spec_starting_with_minus_needs_no_equals_sign(
    capsys: pytest.CaptureFixture[str], command: str
) -> None:
    extra = ["--ssm"] if command == "order" else []
    code, out, err = run(
        capsys, command, "mango", "--sphere", "-1,0,1.5:1,0,1.5:0.01:0:0.1", *extra, "--json"
    )
    assert code == 0, err
    assert json.loads(out)


def test_obstacle_is_an_alias_of_sphere_on_order(capsys: pytest.CaptureFixture[str]) -> None:
    spec = "0.45,-3,0.35:0.45,3,0.35:0.15:0:3.75"
    runs = [
        run(capsys, "order", "vanilla", "--cell", "compact", "--ssm", flag, spec, "--json")
        for flag in ("--sphere", "--obstacle")
    ]
    assert runs[0][0] == runs[1][0] == 0
    assert json.loads(runs[0][1])["events"] == json.loads(runs[1][1])["events"]


def test_order_ssm_json_is_strict(capsys: pytest.CaptureFixture[str]) -> None:
    def refuse(token: str) -> None:
        raise ValueError(f"non-standard JSON token {token}")

    code, out, _ = run(
        capsys,
        "order",
        "vanilla",
        "--cell",
        "compact",
        "--ssm",
        "--sphere",
        "0.3,0.5,0.5:0.3,0.5,0.5:0.05:0:1",
        "--json",
    )
    assert code == 0
    json.loads(out, parse_constant=refuse)
