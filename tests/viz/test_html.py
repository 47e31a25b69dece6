"""The offline HTML viewer, in a real headless Chromium."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from conebot.config import load_cell
from conebot.planning.planner import plan_order
from tests.helpers import hand_over_station


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def test_html_viewer_runs_in_headless_chromium(tmp_path: Path) -> None:
    exe = _chromium()
    if exe is None:
        if os.environ.get("CONEBOT_REQUIRE_CHROMIUM"):
            pytest.fail("chromium is required (CONEBOT_REQUIRE_CHROMIUM) but not installed")
        pytest.skip("Debian's chromium is not installed (.ci/run installs it)")
    pytest.importorskip("plotly")
    from conebot.viz.html import write_html

    cell = load_cell("compact")
    plan = plan_order(["mango"], cell)
    path, n = write_html(plan, cell, tmp_path / "viewer.html", fps=5)
    assert path.stat().st_size > 1_000_000  # plotly.js is embedded: works offline
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--virtual-time-budget=15000",
        "--dump-dom",
        path.as_uri(),
    ]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    body = re.search(r"<body[^>]*>", res.stdout)
    assert body is not None, res.stderr[-2000:]
    tag = body.group(0)
    assert f'data-frames="{n}"' in tag, tag
    assert 'data-errors=""' in tag, tag


def test_html_viewer_plays_the_monitored_timeline(tmp_path: Path) -> None:
    pytest.importorskip("plotly")
    from conebot.safety.ssm import monitor_plan
    from conebot.viz.html import write_html

    cell = load_cell("compact")
    plan = plan_order(["vanilla"], cell)
    person = hand_over_station(cell, "vanilla")
    safe = monitor_plan(plan, cell, [person])
    _, n_plan = write_html(plan, cell, tmp_path / "a.html", fps=2)
    _, n_safe = write_html(plan, cell, tmp_path / "b.html", fps=2, safe=safe, obstacles=[person])
    assert n_plan == int(plan.cycle_time_s * 2) + 1
    assert n_safe == int(safe.cycle_time_s * 2) + 1 > n_plan  # the stop shows as extra time
