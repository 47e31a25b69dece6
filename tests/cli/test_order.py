"""conebot order and serve: the main job's output, JSON schema, errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import run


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
        (("order", "mango", "--csv", "/nonexistent/dir/x.csv"), 2, "--csv: /nonexistent/dir/x.csv"),
        (("order", "mango", "--csv", "x.csv", "--dt", "0"), 2, "--dt must be finite and > 0"),
        (("order", "mango", "--dt", "0.1"), 2, "--dt only applies with --csv"),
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

    src = (Path(__file__).parents[2] / "src/conebot/data/default.toml").read_text()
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


def _cookies_cell(tmp_path: Path) -> Path:
    src = (Path(__file__).parents[2] / "src/conebot/data/compact.toml").read_text()
    src = src.replace('"mango"]', '"Cookies and Cream"]').replace(
        "[stations.mango]", '[stations."cookies and cream"]'
    )
    p = tmp_path / "cookies.toml"
    p.write_text(src)
    return p


def test_serve_splits_lines_on_newlines_only_and_comments_never_order(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """Bug (issue 10): str.splitlines() split on \\f, \\v, \\x85 and \\u2028, shifting line
    numbers and turning comment text into orders."""
    f = tmp_path / "orders.txt"
    f.write_text(
        "vanilla # customer said\fmango\nchocolate\x85vanilla\n# \u2028mango\n"
        "vanilla\u2028chocolate\n",
        encoding="utf-8",
    )
    code, out, err = run(capsys, "serve", str(f), "--cell", "compact", "--json")
    d = json.loads(out)
    assert code == 0, err
    assert [(r["line"], r["order"]) for r in d["served"]] == [
        (1, ["vanilla"]),
        (2, ["chocolate", "vanilla"]),
        (4, ["vanilla", "chocolate"]),
    ]


def test_menu_names_with_spaces_are_orderable_everywhere(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    cell = str(_cookies_cell(tmp_path))
    f = tmp_path / "orders.txt"
    f.write_text("cookies and cream vanilla\nVanilla, Cookies  and cream\ncookies cream\n")
    code, out, err = run(capsys, "serve", str(f), "--cell", cell, "--json")
    d = json.loads(out)
    assert [r["order"] for r in d["served"]] == [
        ["cookies and cream", "vanilla"],
        ["vanilla", "cookies and cream"],
    ]
    assert [r["line"] for r in d["rejected"]] == [3] and "unknown flavor 'cookies'" in err
    code, out, _ = run(capsys, "order", "cookies and cream", "--cell", cell, "--json")
    assert code == 0 and json.loads(out)["order"] == ["cookies and cream"]


def test_menu_names_with_separators_are_refused(tmp_path: Path) -> None:
    from conebot import ConfigError, load_cell

    p = _cookies_cell(tmp_path)
    p.write_text(p.read_text().replace('"Cookies and Cream"]', '"a,b"]'))
    with pytest.raises(ConfigError, match=r"menu\.flavors name 'a,b' contains ','"):
        load_cell(p)


def test_two_writers_of_one_csv_leave_one_whole_file(tmp_path: Path) -> None:
    """Bug (issue 10): two `order --csv same.csv` at once left a file matching neither."""
    out = tmp_path / "same.csv"
    cmds = [
        [sys.executable, "-m", "conebot.cli", "order", *o, "--csv", str(out), "--dt", "0.001"]
        for o in (["vanilla"], ["mango", "chocolate", "vanilla"])
    ]
    whole = []
    for k, c in enumerate(cmds):
        subprocess.run(
            [*c[:-3], str(tmp_path / f"ref{k}.csv"), *c[-2:]], check=True, capture_output=True
        )
        whole.append((tmp_path / f"ref{k}.csv").read_bytes())
    for _ in range(3):
        procs = [subprocess.Popen(c, stdout=subprocess.DEVNULL) for c in cmds]
        assert all(p.wait() == 0 for p in procs)
        assert out.read_bytes() in whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ref0.csv", "ref1.csv", "same.csv"]


def test_a_closed_stdout_is_no_traceback(tmp_path: Path) -> None:
    """`conebot … | head`: the reader is gone before the output is written."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "conebot.cli", "order", "vanilla"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait() in (0, 1)
    assert "Traceback" not in err and "BrokenPipe" not in err, err


def test_a_terminal_that_cannot_show_unicode_gets_ascii(tmp_path: Path) -> None:
    import os

    env = {**os.environ, "PYTHONIOENCODING": "ascii"}
    for args in (["order", "vanilla"], ["order", "--help"], ["fk", "0", "0", "0"]):
        res = subprocess.run(
            [sys.executable, "-m", "conebot.cli", *args],
            capture_output=True,
            text=True,
            env=env,
            check=False,
        )
        assert res.returncode in (0, 2) and "Traceback" not in res.stderr, res.stderr
        assert "?" in res.stdout + res.stderr or args[0] == "fk"  # '→', '×' became '?'


@pytest.mark.parametrize("from_stdin", [False, True])
def test_serve_names_undecodable_bytes_alike_from_file_and_stdin(
    tmp_path: Path, from_stdin: bool
) -> None:
    f = tmp_path / "orders.txt"
    f.write_bytes(b"vanilla\n\xffmango\n")
    args = [sys.executable, "-m", "conebot.cli", "serve", "-" if from_stdin else str(f)]
    with f.open("rb") as fh:
        res = subprocess.run(
            args, stdin=fh if from_stdin else None, capture_output=True, text=True, check=False
        )
    assert res.returncode == 2
    assert res.stderr.strip().endswith(":2: not UTF-8 text (byte 0xff)"), res.stderr


def test_order_json_reports_the_peak_torque_ratio_per_joint(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from conebot.config import load_cell
    from conebot.dynamics.feasibility import torque_check
    from conebot.planning import plan_order

    code, out, _ = run(capsys, "order", "mango", "--cell", "compact", "--json")
    assert code == 0
    ratio = json.loads(out)["peak_torque_ratio"]
    cell = load_cell("compact")
    assert ratio == list(torque_check(plan_order(["mango"], cell), cell.arm).peak_ratio)
    assert len(ratio) == 4 and all(0 < r < 1 for r in ratio)
