"""The command line: values, JSON schemas, exit codes and one-line errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from conebot.cli import main


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_fk_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "fk", "0", "0", "0", "0", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["T"][0][3] == pytest.approx(math.sqrt(2))
    assert data["T"][2][3] == pytest.approx(2 - math.sqrt(2))
    assert len(data["frames"]) == 5 and data["frames"][1] == [0, 0, 1]


def test_fk_degrees_and_negative_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "fk", "-90", "0", "0", "45", "--deg", "--json")
    assert code == 0
    T = json.loads(out)["T"]
    assert T[1][3] == pytest.approx(-(math.sqrt(0.5) + 1))  # level link 4, facing −y


def test_jacobian_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "jacobian", "0.1", "0.2", "0.3", "0.4", "--json")
    data = json.loads(out)
    assert code == 0 and data["rank"] == 4
    assert len(data["J"]) == 6 and len(data["J"][0]) == 4 and len(data["singular_values"]) == 4


def test_singularity_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "singularity", "0", "0", "135", "0", "--deg", "--json")
    data = json.loads(out)
    assert code == 0
    assert data["class"] == "elbow-stretched" and data["rank"] == 3
    assert data["margin"] == pytest.approx(0, abs=1e-12)
    assert set(data) >= {"rank", "singular_values", "task_det", "class", "margin"}


def test_paper_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys, "singularity", "45", "45", "32", "81", "--deg", "--paper-table", "--json"
    )
    data = json.loads(out)
    assert code == 0 and data["rank"] == 3
    assert [round(s, 4) for s in data["singular_values"]] == [3.3671, 0.8373, 0.2658, 0.0]


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("fk", "0", "0", "0"), "expected 4 joint values, got 3"),
        (("fk", "0", "0", "0", "0", "0"), "expected 4 joint values, got 5"),
        (("fk", "0", "x", "0", "0"), "value 2 must be a number, got 'x'"),
        (("fk", "0", "nan", "0", "0"), "value 2 must be finite, got 'nan'"),
        (("jacobian", "inf", "0", "0", "0"), "value 1 must be finite"),
        (("singularity", "0", "0", "0", "0", "--arm", "/does/not/exist.toml"), "file not found"),
        (("fk", "0", "0", "0", "0", "--bogus"), "unrecognized arguments: --bogus"),
        (("teleport",), "invalid choice: 'teleport'"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    capsys: pytest.CaptureFixture[str], args: tuple[str, ...], match: str
) -> None:
    code, _, err = run(capsys, *args)
    assert code == 2
    assert match in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_invalid_arm_file_exits_2(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(
        "[arm]\nd1_m=1\na2_m=0\na3_m=1\na4_m=1\ngamma_deg=45\nacceleration_max_deg_s2=10\n"
    )
    code, _, err = run(capsys, "fk", "0", "0", "0", "0", "--arm", str(p))
    assert code == 2 and "bad.toml: arm: a2 = 0.0 m is invalid; allowed: > 0" in err


def test_symbolic_cli(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "symbolic", "--jacobian", "--latex")
    assert code == 0 and "\\sin" in out and "a_{4}" in out
    code, out, _ = run(capsys, "symbolic")
    assert code == 0 and out.startswith("T04[1,1] = cos(q1)*cos(-gamma + q2 + q3 + q4)")


def test_console_script_help_runs() -> None:
    res = subprocess.run(
        [sys.executable, "-m", "conebot.cli", "--help"], capture_output=True, text=True, check=False
    )
    assert res.returncode == 0 and "examples:" in res.stdout


# --- the main job -----------------------------------------------------------------------------


def test_order_json_schema(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "order", "vanilla", "chocolate", "mango", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["order"] == ["vanilla", "chocolate", "mango"] and d["feasible"] is True
    assert 0 < d["cycle_time_s"] < 60
    assert [s["from"] for s in d["segments"]] == [
        "home",
        "cone",
        "vanilla",
        "chocolate",
        "mango",
        "customer",
    ]
    assert {"station", "start_s", "duration_s"} <= set(d["dwells"][0])
    assert all(len(s["q_from"]) == 4 and len(s["q_to"]) == 4 for s in d["segments"])
    c = d["checks"]
    assert c["limits_ok"] is True and c["level_error_max_rad"] <= 1e-9
    assert c["min_singularity_margin"] > 0.05 and c["max_cone_accel_mps2"] is None


def test_order_text_and_csv(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    csv = tmp_path / "cycle.csv"
    code, out, _ = run(capsys, "order", "Mango", "--csv", str(csv), "--dt", "0.05")
    assert code == 0 and "verifier" in out and "PASS" in out and "cycle time" in out
    import numpy as np

    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "q1"] and header[-1] == "qdd4" and data.shape[1] == 13
    assert np.all(np.diff(data[:, 0]) > 0)


def test_order_compact_cell_reports_cone_limit(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys, "order", "vanilla", "chocolate", "mango", "--cell", "compact", "--json"
    )
    d = json.loads(out)
    assert code == 0 and d["cycle_time_s"] < 27 and d["law"] == "jerk"
    assert d["checks"]["max_cone_accel_mps2"] <= 2.5 * (1 + 1e-9) and d["cone_slowdown_s"] > 0


@pytest.mark.parametrize(
    ("args", "code", "match"),
    [
        (("order", "pistachio"), 2, "unknown flavor 'pistachio'; menu: vanilla, chocolate, mango"),
        (("order",), 2, "an order has 1 to 3 flavors, got 0"),
        (("order", "mango", "mango", "mango", "mango"), 2, "got 4"),
        (("order", "mango", "--cell", "nowhere.toml"), 2, "nowhere.toml: file not found"),
        (("order", "mango", "--law", "warp"), 2, "invalid choice: 'warp'"),
        (("order", "mango", "--cell", "compact", "--law", "bang-bang"), 1, "jerk limit exceeded"),
        (("order", "mango", "--csv", "/nonexistent/dir/x.csv"), 2, "--csv /nonexistent/dir/x.csv"),
        (("order", "mango", "--dt", "0"), 2, "--dt must be finite and > 0"),
    ],
)
def test_order_errors(
    capsys: pytest.CaptureFixture[str], args: tuple[str, ...], code: int, match: str
) -> None:
    got, _, err = run(capsys, *args)
    assert got == code and match in err and "Traceback" not in err


def test_order_over_the_cycle_limit_exits_1(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:

    src = (Path(__file__).parent.parent / "src/conebot/data/default.toml").read_text()
    p = tmp_path / "slow.toml"
    p.write_text(src.replace("max_cycle_s = 60.0", "max_cycle_s = 20.0"))
    code, out, err = run(capsys, "order", "mango", "--cell", str(p), "--json")
    assert code == 1 and "over its max_cycle_s = 20 s" in err
    assert json.loads(out)["feasible"] is False


def test_serve_skips_bad_lines_and_serves_the_rest(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    f = tmp_path / "orders.txt"
    f.write_text(
        "vanilla\n# a comment\n\nchocolate, mango\npistachio\nmango mango mango mango\n"
        "Vanilla Vanilla\n"
    )
    code, out, err = run(capsys, "serve", str(f), "--json")
    d = json.loads(out)
    assert code == 1  # some lines could not be served
    assert [r["line"] for r in d["served"]] == [1, 4, 7]
    assert [r["line"] for r in d["rejected"]] == [5, 6]
    assert f"{f}:5: unknown flavor 'pistachio'" in err
    starts = [r["start_s"] for r in d["served"]]
    cycles = [r["cycle_time_s"] for r in d["served"]]
    assert starts == pytest.approx([0, cycles[0], cycles[0] + cycles[1]])
    assert d["orders_per_hour"] == pytest.approx(3600 * 3 / sum(cycles))


def test_serve_all_good_exits_0(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    f = tmp_path / "o.txt"
    f.write_text("vanilla\nmango chocolate\n")
    code, out, _ = run(capsys, "serve", str(f))
    assert code == 0 and "served 2 order(s)" in out and "orders/hour" in out


# --- collisions and SSM --------------------------------------------------------------------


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
    assert set(fc) == {"t_s", "link", "obstacle", "distance_m"} and fc["obstacle"] == "sphere1"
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
        (("order", "mango", "--obstacle=0,0,0:1,1,1:0.1:0:1"), "--obstacle needs --ssm"),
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
