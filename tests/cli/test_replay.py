"""``conebot run --record``, ``conebot simulate --record`` and ``conebot replay``: the report of
a file is the run's own report, the pictures are drawn, bad input is exit 2 in one line."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from conebot.cli import main
from conebot.config import load_cell
from conebot.planning import plan_order
from conebot.robot.recorder import FlightRecorder
from conebot.robot.recording import read_recording
from tests.helpers import run

pytest.importorskip("mcap")
pytest.importorskip("rosbags")
SRC = Path(__file__).parents[2] / "src"
CELL = load_cell("compact")


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:  # type: ignore[type-arg]
    path = tmp_path_factory.mktemp("replay") / "run.mcap"
    out = io.StringIO()  # module scope: no capsys
    with contextlib.redirect_stdout(out):
        code = main(
            [
                "run",
                "mango",
                "--cell",
                "compact",
                "--json",
                "--record",
                str(path),
                "--sphere",
                "0.6,-0.8,0.3:0.6,0.8,0.3:0.15:0:12",
            ]
        )
    assert code == 0
    return path, json.loads(out.getvalue())


def test_replay_reports_what_run_reported(
    capsys: pytest.CaptureFixture[str], recorded: tuple[Path, dict]
) -> None:  # type: ignore[type-arg]
    path, ran = recorded
    assert ran["recording"] == str(path)
    code, out, _ = run(capsys, "replay", str(path), "--json")
    assert code == 0
    rep = json.loads(out)
    assert rep["tracking_error_max_rad"] == ran["tracking_error_max_rad"]
    assert rep["cycles"] == ran["cycles"] and rep["duration_s"] == ran["measured_cycle_s"]
    assert rep["outcome"] == ran["outcome"] and rep["order"] == ran["order"] == ["mango"]
    assert rep["events"]["ssm"] == len(ran["ssm_events"]) > 0
    assert (rep["source"], rep["driver"], rep["cell"]) == ("run", "ideal", "compact")
    code, text, _ = run(capsys, "replay", str(path))
    assert code == 0 and f"{ran['cycles']} cycles at 100 Hz" in text and "done" in text
    # one reading a cycle, so one JointState and one TF a cycle (the JSON's counts agree)
    assert f"/joint_states {ran['cycles']}, " in text and f"/tf {ran['cycles']}, " in text
    assert rep["topics"]["/joint_states"] == rep["topics"]["/tf"] == ran["cycles"]


def test_replay_draws_the_run(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, recorded: tuple[Path, dict]
) -> None:  # type: ignore[type-arg]
    path, _ = recorded
    png, gif = tmp_path / "run.png", tmp_path / "run.gif"
    code, out, err = run(
        capsys,
        "replay",
        str(path),
        "--plot",
        str(png),
        "--animate",
        str(gif),
        "--fps",
        "2",
        "--speed",
        "10",
        "--size",
        "800x700",
    )
    assert code == 0, err
    for p in (png, png.with_name("run_tcp.png"), gif):
        assert p.stat().st_size > 1000 and f"wrote {p}" in out
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == int(read_recording(path).t[-1] / 10 * 2) + 1


def test_the_twin_s_recording_reports_its_tracking_error(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    pytest.importorskip("mujoco")
    path = tmp_path / "twin.mcap"
    code, out, _ = run(
        capsys,
        "run",
        "vanilla",
        "--cell",
        "compact",
        "--driver",
        "mujoco",
        "--json",
        "--record",
        str(path),
    )
    assert code == 0
    ran = json.loads(out)
    code, out, _ = run(capsys, "replay", str(path), "--json")
    rep = json.loads(out)
    assert min(rep["tracking_error_max_rad"]) > 1e-5  # the servo's error, not zero
    assert rep["tracking_error_max_rad"] == ran["tracking_error_max_rad"]
    assert rep["cycles"] == ran["cycles"] and rep["driver"] == "mujoco"


def test_simulate_records_at_the_control_rate(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    from conebot.sim import simulate
    from conebot.sim.record import record_simulation, sample_steps

    plan = plan_order(["mango"], CELL)
    res = simulate(plan, CELL)
    path = tmp_path / "sim.mcap"
    with FlightRecorder(path, CELL, info={"source": "simulate"}) as rec:
        record_simulation(rec, res, plan)
    idx = sample_steps(res, CELL.driver.rate_hz)
    assert np.all(np.diff(res.t[idx]) <= 0.01 + 1e-9) and idx[-1] == res.t.size - 1
    back = read_recording(path)
    np.testing.assert_array_equal(back.q, res.q[idx])
    np.testing.assert_array_equal(back.q_cmd, res.q_ref[idx])
    np.testing.assert_allclose(back.t, res.t[idx], atol=1e-9)
    rep = back.report()
    want = np.max(np.abs(res.q[idx] - res.q_ref[idx]), axis=0)
    assert rep["tracking_error_max_rad"] == want.tolist()
    assert rep["outcome"] == res.verdict and rep["cycles"] == idx.size
    assert [e["label"] for e in back.events if e["kind"] == "segment"] == [
        s.label for s in plan.segments
    ]


def test_simulate_record_flag(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    path = tmp_path / "s.mcap"
    code, out, _ = run(
        capsys, "simulate", "mango", "--cell", "compact", "--json", "--record", str(path)
    )
    assert code == 0 and json.loads(out)["recording"] == str(path)
    assert read_recording(path).report()["source"] == "simulate"


@pytest.mark.parametrize(
    "args", [("run", "mango", "--cell", "compact"), ("simulate", "mango", "--cell", "compact")]
)
def test_record_needs_an_mcap_name(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, args: tuple[str, ...]
) -> None:
    code, _, err = run(capsys, *args, "--record", str(tmp_path / "x.bag"))
    assert code == 2 and "--record must name an .mcap file" in err
    assert len(err.strip().splitlines()) == 1


def test_replay_of_a_bad_file_is_exit_2_naming_it(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("not a recording")
    for path, why in ((text, "not an MCAP file"), (tmp_path / "absent.mcap", "cannot read")):
        code, out, err = run(capsys, "replay", str(path))
        assert code == 2 and out == ""
        assert err.strip() == err.strip().splitlines()[0]  # one line
        assert err.startswith(f"conebot replay: error: {path}: {why}")


def test_replay_without_a_recorded_cell_asks_for_one(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = tmp_path / "nocell.mcap"
    with FlightRecorder(path, replace(CELL, source="built in code")) as rec:
        for k in range(3):
            rec.measured(k * 0.01, np.zeros(4), np.zeros(4), None)
            rec.commanded(k * 0.01, np.zeros(4))
    assert read_recording(path).cell_toml is None
    code, _, err = run(capsys, "replay", str(path), "--plot", str(tmp_path / "p.png"))
    assert code == 2 and "carries no cell; give --cell CELL" in err
    code, _, err = run(
        capsys, "replay", str(path), "--plot", str(tmp_path / "p.png"), "--cell", "compact"
    )
    assert code == 0, err


def test_recording_is_lazy_import_conebot_and_help_load_no_mcap() -> None:
    code = (
        "import sys, conebot, contextlib, io\n"
        "from conebot.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
        "    main(['--help'])\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('mcap', 'rosbags')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(SRC)},
        check=True,
    ).stdout
    assert out.strip() == "[]"
