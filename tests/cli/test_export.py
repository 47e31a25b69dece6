"""conebot export: each kind writes a file its reader accepts; usage errors exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers import run


def test_urdf_and_mjcf(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    u, m = tmp_path / "arm.urdf", tmp_path / "cell.xml"
    code, out, _ = run(capsys, "export", "urdf", "--cell", "compact", "-o", str(u), "--json")
    assert code == 0 and json.loads(out)["file"] == str(u)
    assert '<robot name="compact">' in u.read_text()
    code, out, _ = run(capsys, "export", "mjcf", "--cell", "compact", "-o", str(m))
    assert code == 0 and "wrote" in out
    mujoco = pytest.importorskip("mujoco")
    assert mujoco.MjModel.from_xml_path(str(m)).nu == 4


def test_trajectory(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = tmp_path / "plan.json"
    code, out, _ = run(
        capsys, "export", "trajectory", "mango", "-o", str(path), "--dt", "0.1", "--json"
    )
    assert code == 0
    msg = json.loads(path.read_text())
    assert msg["joint_names"] == ["joint1", "joint2", "joint3", "joint4"]
    assert json.loads(out)["cycle_time_s"] > 0


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["export", "urdf", "mango", "-o", "x.urdf"], "export urdf takes no FLAVOR"),
        (["export", "trajectory", "mango", "-o", "x.yaml", "--dt", "0"], "--dt must be finite"),
        (["export", "mjcf", "--dt", "0.1", "-o", "x.xml"], "--dt only applies"),
        (["export", "trajectory", "pistachio", "-o", "x.yaml"], "unknown flavor 'pistachio'"),
        (["export", "urdf", "-o", " "], "empty file name"),
        (["export", "urdf", "-o", "/no/such/dir/x.urdf"], r"-o/--output: .*cannot write"),
    ],
)
def test_usage_errors_exit_2(
    capsys: pytest.CaptureFixture[str], argv: list[str], match: str
) -> None:
    import re

    code, _, err = run(capsys, *argv)
    assert code == 2 and re.search(match, err), err


@pytest.mark.parametrize("fmt", ["moveit", "urdf"])
def test_an_output_name_the_system_cannot_look_up_is_a_usage_error(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, fmt: str
) -> None:
    """Bug: ``export moveit -o NAME`` with a 300-character name raised ENAMETOOLONG."""
    code, out, err = run(capsys, "export", fmt, "-o", str(tmp_path / ("b" * 300)))
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "File name too long" in err
