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
