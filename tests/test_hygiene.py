"""The test suite's own rules: the slow tests are marked and still run in CI, and every frozen
oracle copy names, in one form, the source file and the commit it was copied from."""

from __future__ import annotations

import re
import subprocess
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
TESTS = ROOT / "tests"
HEADER = re.compile(r"^# Frozen oracle: (src/conebot/\S+\.py) at ([0-9a-f]{7,40}), verbatim[ .]")
"""The first line of every frozen copy (the sentence may go on, on the next comment lines)."""
FROZEN = sorted(p for p in TESTS.glob("*/frozen/*.py") if p.read_text("utf-8").strip())


def _pytest_options() -> dict[str, object]:
    with open(ROOT / "pyproject.toml", "rb") as f:
        out: dict[str, object] = tomllib.load(f)["tool"]["pytest"]["ini_options"]
    return out


def test_the_slow_marker_is_registered_and_the_default_run_keeps_it() -> None:
    opts = _pytest_options()
    assert any(str(m).startswith("slow:") for m in opts["markers"])  # type: ignore[attr-defined]
    assert not re.search(r"(^|\s)-m\b", str(opts["addopts"])), opts["addopts"]


def test_ci_runs_the_slow_tests() -> None:
    """.ci/run's pytest calls select no markers, so the whole suite (slow too) runs there."""
    run = (ROOT / ".ci" / "run").read_text("utf-8")
    calls = [line for line in run.splitlines() if "-m pytest" in line]
    assert calls
    for line in calls:
        assert not re.search(r"\s-m\s+(?!pytest)", line), line
        assert "not slow" not in line, line


def test_the_marked_tests_are_the_long_ones() -> None:
    marked = {
        p.relative_to(TESTS).as_posix()
        for p in TESTS.rglob("test_*.py")
        if "@pytest.mark.slow" in p.read_text("utf-8")
    }
    assert marked >= {"shop/test_concurrency.py", "cli/test_fuzz.py"}, marked


@pytest.mark.parametrize("path", FROZEN, ids=lambda p: p.relative_to(TESTS).as_posix())
def test_a_frozen_copy_says_what_it_was_copied_from(path: Path) -> None:
    first = path.read_text("utf-8").splitlines()[0]
    assert HEADER.match(first), f"{path}: the first line should read like {HEADER.pattern!r}"


def test_every_frozen_oracle_header_has_the_one_form() -> None:
    """Inline copies inside test files use the same header, above the copied code."""
    lines = [
        (p, line)
        for p in TESTS.rglob("*.py")
        if p != Path(__file__)
        for line in p.read_text("utf-8").splitlines()
        if "Frozen oracle:" in line
    ]
    assert len(lines) >= len(FROZEN) + 4
    for p, line in lines:
        m = HEADER.match(line)
        assert m, f"{p}: {line!r}"
        assert (ROOT / m.group(1)).exists() or _known(m.group(1), m.group(2)), line


def _known(path: str, commit: str) -> bool:
    """Whether ``path`` existed at ``commit`` (a source since moved or removed); without git
    (a source tarball) only today's paths can be checked."""
    try:
        r = subprocess.run(
            ["git", "cat-file", "-e", f"{commit}:{path}"],
            cwd=ROOT,
            capture_output=True,
            check=False,
        )
    except OSError:
        return False
    return r.returncode == 0
