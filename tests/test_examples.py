"""The numbered examples are documentation: each runs as written, from a fresh folder."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).parents[1] / "examples").glob("[0-9][0-9]_*.py"))


def test_the_numbered_examples_are_all_there() -> None:
    names = [p.stem for p in EXAMPLES]
    assert names == ["01_fk", "02_ik", "03_order", "04_collide", "05_ssm", "06_pictures"]


@pytest.mark.parametrize("script", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs(script: Path, tmp_path: Path) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg"}
    res = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() and "Traceback" not in res.stderr
    if script.stem == "06_pictures":
        assert (tmp_path / "arm.png").stat().st_size > 10_000
