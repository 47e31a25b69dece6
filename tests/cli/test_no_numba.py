"""The short commands never import numba (issue 25): its ≈0.7 s load would be most of their
start-up. Each runs in a fresh interpreter, which then reports whether ``numba`` is in
``sys.modules``. Compiled kernels load only on paths that do enough work to hide that load
(the rule of :mod:`conebot.model._jit`; for inverse dynamics, :func:`conebot.dynamics.
rnea_kernel.use_kernel`)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import conebot

SRC = str(Path(conebot.__file__).resolve().parents[1])
PROBE = """import sys
from conebot.cli.main import main
try:
    code = main(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
print("@@", code, "numba" in sys.modules)
"""
ORDER = ["vanilla", "chocolate", "mango"]
Q = ["0.1", "0.2", "0.3", "0.4"]
SHORT = {
    "help": ["--help"],
    "order": ["order", *ORDER],
    "serve": ["serve", "one.txt"],
    "fk": ["fk", *Q],
    "jacobian": ["jacobian", *Q],
    "singularity": ["singularity", *Q],
    "ik": ["ik", "0.5", "0.2", "0.6"],
    "symbolic": ["symbolic"],
    "export urdf": ["export", "urdf", "-o", "arm.urdf"],
    "export srdf": ["export", "srdf", "-o", "arm.srdf"],
    "export moveit": ["export", "moveit", "pkg"],
    "export mjcf": ["export", "mjcf", "-o", "cell.xml"],
    "export trajectory": ["export", "trajectory", *ORDER, "-o", "plan.json"],
    "export bag": ["export", "bag", *ORDER, "-o", "bag"],
}
"""The short commands of issue 25, on the default cell (``serve``: one order)."""


def run_probe(argv: list[str], cwd: Path) -> tuple[int, bool]:
    """Run ``conebot argv`` in a fresh interpreter in cwd: (exit code, numba imported)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([SRC, os.environ.get("PYTHONPATH", "")])}
    out = subprocess.run(
        [sys.executable, "-c", PROBE, *argv],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    last = [line for line in out.stdout.splitlines() if line.startswith("@@ ")]
    assert last, f"conebot {' '.join(argv)} printed no report; stderr: {out.stderr[-2000:]}"
    _, code, numba = last[-1].split()
    return int(code), numba == "True"


@pytest.mark.parametrize("name", SHORT)
def test_a_short_command_never_imports_numba(name: str, tmp_path: Path) -> None:
    if name == "export bag":
        pytest.importorskip("rosbags")
    (tmp_path / "one.txt").write_text(" ".join(ORDER) + "\n", encoding="utf-8")
    code, numba = run_probe(SHORT[name], tmp_path)
    assert code == 0, f"conebot {' '.join(SHORT[name])} exited {code}"
    assert not numba, f"conebot {' '.join(SHORT[name])} imported numba"


def test_the_probe_sees_numba_when_a_command_loads_it(tmp_path: Path) -> None:
    """The check can fail: a command that runs a compiled kernel (``order --ssm``: the SSM
    monitor) reports numba."""
    pytest.importorskip("numba")
    code, numba = run_probe(
        ["order", "vanilla", "--ssm", "--sphere", "-2,0,0.8:2,0,0.8:0.25:0:20"], tmp_path
    )
    assert code in (0, 1) and numba
