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
    assert code == 2 and "bad.toml: arm.a2_m = 0 is invalid; allowed: (0, 100] [m]" in err


def test_console_script_help_runs() -> None:
    res = subprocess.run(
        [sys.executable, "-m", "conebot.cli", "--help"], capture_output=True, text=True, check=False
    )
    assert res.returncode == 0 and "examples:" in res.stdout


COMMANDS = (
    "order",
    "serve",
    "fk",
    "jacobian",
    "singularity",
    "symbolic",
    "ik",
    "ik-compare",
    "collide",
    "show",
    "workspace",
    "export",
    "simulate",
    "run",
    "arm",
    "replay",
    "shop",
    "sweep",
)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help_with_examples(
    capsys: pytest.CaptureFixture[str], command: str
) -> None:
    code, out, _ = run(capsys, command, "--help")
    assert code == 0 and "examples:" in out and f"conebot {command}" in out


def test_no_command_lists_a_flag_it_ignores(capsys: pytest.CaptureFixture[str]) -> None:
    _, out, _ = run(capsys, "show", "--help")
    assert "--json" not in out and "--arm" not in out
    _, out, _ = run(capsys, "workspace", "--help")
    assert "--json" not in out and "--deg" not in out


def test_every_subcommand_is_tested_for_help() -> None:
    from conebot.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == set(COMMANDS)  # type: ignore[union-attr]


def test_python_dash_m_conebot_cli_runs_a_command() -> None:
    res = subprocess.run(
        [sys.executable, "-m", "conebot.cli", "fk", "0", "0", "0", "0", "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert res.returncode == 0 and '"T"' in res.stdout


def test_ctrl_c_anywhere_exits_130_with_one_line(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """No traceback: the exit code a shell gives a command that SIGINT stopped (128 + 2)."""
    import conebot.cli.kinematics as kinematics

    def interrupted(*_: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(kinematics, "fk", interrupted)
    code, out, err = run(capsys, "fk", "0", "0", "0", "0")
    assert (code, out, err) == (130, "", "conebot fk: interrupted\n")
