"""conebot simulate: the report, its JSON, the exit code of a spill, the video, usage errors."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import run

pytest.importorskip("mujoco")


def test_json_report_and_exit_codes(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "simulate", "mango", "--cell", "compact", "--json")
    d = json.loads(out)
    assert code == 0 and d["verdict"] == "served" and d["control"] == "ff"
    assert len(d["tracking_error_mrad"]) == 4 and max(d["tracking_error_mrad"]) < 1
    assert d["torque_limit_nm"] == [12.0, 12.0, 6.0, 2.0] and d["contacts"] == []
    assert d["tcp_accel_bound_mps2"] == 2.5
    code, out, _ = run(capsys, "simulate", "mango", "--cell", "compact", "--control", "pd")
    assert code == 1 and "spilled" in out.splitlines()[0]


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["simulate", "mango", "--video", "x.gif"], "--video must name an .mp4 file"),
        (["simulate", "mango", "--fps", "5"], "--fps only applies with --video"),
        (["simulate", "pistachio"], "unknown flavor 'pistachio'"),
        (["simulate", "mango", "--control", "lqr"], "invalid choice: 'lqr'"),
    ],
)
def test_usage_errors_exit_2(
    capsys: pytest.CaptureFixture[str], argv: list[str], match: str
) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2 and match in err, err


def test_video_renders_offscreen(tmp_path: Path) -> None:
    """A fresh process, so MuJoCo picks its OpenGL (EGL without a display) at import."""
    iio = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "cycle.mp4"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[2] / "src")}
    env.pop("DISPLAY", None)
    run_ = subprocess.run(
        [
            sys.executable,
            "-m",
            "conebot.cli",
            "simulate",
            "mango",
            "--cell",
            "compact",
            "--video",
            str(out),
            "--fps",
            "1",
            "--json",
        ],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    if run_.returncode == 2 and "cannot render offscreen" in run_.stderr:
        pytest.skip(f"no offscreen OpenGL here: {run_.stderr.strip()}")
    assert run_.returncode == 0, run_.stderr
    assert json.loads(run_.stdout)["video"] == str(out)
    reader = iio.read_frames(str(out))
    meta = next(reader)
    frames = [f for f in reader]
    import math

    import numpy as np

    from conebot import load_cell, plan_order

    cycle = plan_order(["mango"], load_cell("compact")).cycle_time_s  # 11.78 s
    assert meta["size"] == (640, 480) and len(frames) == math.floor(cycle * 1) + 1  # 1 fps

    img = np.frombuffer(frames[5], np.uint8)
    assert img.std() > 5  # a picture, not a blank frame


def test_the_fallback_video_draws_the_simulated_motion(tmp_path: Path) -> None:
    """Where MuJoCo cannot render, conebot's renderer draws the simulated joint angles."""
    pytest.importorskip("matplotlib")
    iio = pytest.importorskip("imageio_ffmpeg")
    import numpy as np

    from conebot.cli.simulate import _Replayed, fallback_video
    from conebot.config import load_cell
    from conebot.planning import plan_order
    from conebot.sim import simulate

    cell = load_cell("compact")
    plan = plan_order(["mango"], cell)
    res = simulate(plan, cell)
    q = _Replayed(plan, res).evaluate(res.t[::100])[0]
    np.testing.assert_array_equal(q, res.q[::100])  # the simulated states, not the plan's
    out = tmp_path / "fallback.mp4"
    fallback_video(plan, res, cell, str(out), 1.0)
    reader = iio.read_frames(str(out))
    next(reader)
    import math

    assert len(list(reader)) == math.floor(float(res.t[-1]) * 1.0) + 1  # 1 fps over the cycle
