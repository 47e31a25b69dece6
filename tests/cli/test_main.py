"""The command line as a whole: exit codes, one-line errors, help."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import run


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("fk", "0", "0", "0"), "expected 4 joint values, got 3"),
        (("fk", "0", "0", "0", "0", "0"), "expected 4 joint values, got 5"),
        (("fk", "0", "x", "0", "0"), "Q1..Q4: value 2 = 'x' is not a number"),
        (("fk", "0", "nan", "0", "0"), "Q1..Q4: value 2 = 'nan' is not finite"),
        (("jacobian", "inf", "0", "0", "0"), "value 1 = 'inf' is not finite"),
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


def test_console_script_help_runs() -> None:
    res = subprocess.run(
        [sys.executable, "-m", "conebot.cli", "--help"], capture_output=True, text=True, check=False
    )
    assert res.returncode == 0 and "examples:" in res.stdout
