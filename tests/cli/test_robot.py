"""conebot run and conebot arm: one order closed loop on a driver, bring-up, and the errors an
absent, wrong or busy arm gives (exit 2, one line, no traceback, no hang)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.planning import plan_order
from tests.helpers import run

SRC = Path(__file__).parents[2] / "src"


def test_run_serves_an_order_on_the_ideal_arm(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "run", "vanilla", "mango", "--cell", "compact", "--json")
    assert code == 0
    d = json.loads(out)
    plan = plan_order(["vanilla", "mango"], load_cell("compact"))
    assert d["outcome"] == "done" and d["driver"] == "ideal" and d["rate_hz"] == 100
    assert d["planned_cycle_s"] == plan.cycle_time_s
    assert abs(d["measured_cycle_s"] - plan.cycle_time_s) <= 0.01  # one control period
    assert d["cycles"] == math.ceil(plan.cycle_time_s * 100 - 1e-9)
    assert d["tracking_error_max_deg"] == [0.0] * 4 and d["faults"] == []
    np.testing.assert_allclose(d["final_q_rad"], plan.arrivals[-1][1], atol=1e-12)


def test_run_with_a_person_in_the_way_reports_the_monitor_s_events(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, _ = run(
        capsys,
        "run",
        "mango",
        "--cell",
        "compact",
        "--json",
        "--sphere",
        "0.6,-0.8,0.3:0.6,0.8,0.3:0.15:0:12",
    )
    d = json.loads(out)
    assert code == 0 and d["outcome"] == "done"
    kinds = [e["kind"] for e in d["ssm_events"]]
    assert "slowdown" in kinds and all(
        e["who"] == "person1" for e in d["ssm_events"] if e["kind"] in ("slowdown", "stop")
    )
    assert d["measured_cycle_s"] > d["planned_cycle_s"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--port", "/no/tty"), "--port /no/tty: only the dynamixel driver has a port"),
        (("--driver", "dynamixel"), "--driver dynamixel needs --port DEV"),
        (("--baud", "12"), "--baud"),
    ],
)
def test_run_usage_errors(
    capsys: pytest.CaptureFixture[str], args: tuple[str, ...], message: str
) -> None:
    code, _, err = run(capsys, "run", "vanilla", "--cell", "compact", *args)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1


def test_an_absent_or_wrong_serial_port_is_exit_2_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("dynamixel_sdk")
    absent = tmp_path / "ttyUSB9"
    plain = tmp_path / "notatty"
    plain.write_text("hello")
    for port in (absent, plain):
        t0 = time.monotonic()
        code, _, err = run(
            capsys,
            "arm",
            "status",
            "--cell",
            "compact",
            "--driver",
            "dynamixel",
            "--port",
            str(port),
        )
        assert code == 2, err
        assert str(port) in err and len(err.strip().splitlines()) == 1
        assert "Traceback" not in err and time.monotonic() - t0 < 10
    assert plain.read_text() == "hello"  # nothing written to it


def test_arm_status_and_home_on_the_emulated_bus(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("dynamixel_sdk")
    pytest.importorskip("termios")
    from tests.robot.dxl_emulator import Bus

    cell = load_cell("compact")
    ids = list(cell.driver.ids)
    # the arm stands 20° of joint 1 away from home (somebody moved it by hand)
    q = cell.station("home").q + np.array([math.radians(20), 0, 0, 0])
    ticks = [round(2048 + (q[j] - 0.0) * 4096 / (2 * math.pi)) for j in range(4)]
    with Bus(
        ids, {1: 1120, 2: 1120, 3: 1120, 4: 1020}, positions=dict(zip(ids, ticks, strict=True))
    ) as b:
        code, out, err = run(
            capsys,
            "arm",
            "status",
            "--cell",
            "compact",
            "--driver",
            "dynamixel",
            "--port",
            b.port,
            "--json",
        )
        assert code == 0, err
        d = json.loads(out)
        np.testing.assert_allclose(d["before"]["q_rad"], q, atol=math.pi / 4096)
        code, out, err = run(
            capsys,
            "arm",
            "home",
            "--cell",
            "compact",
            "--driver",
            "dynamixel",
            "--port",
            b.port,
            "--json",
        )
        assert code == 0, err
        d = json.loads(out)
        assert d["outcome"] == "done" and 0 < d["duration_s"] < 3
        home_ticks = [round(2048 + x * 4096 / (2 * math.pi)) for x in cell.station("home").q]
        assert [round(s.position) for s in b.servos.values()] == home_ticks


def test_a_second_controller_on_a_held_port_is_refused(tmp_path: Path) -> None:
    pytest.importorskip("dynamixel_sdk")
    pytest.importorskip("termios")
    from conebot._lock import ProcessLock, port_lock_path
    from tests.robot.dxl_emulator import Bus

    with Bus([1, 2, 3, 4]) as b:
        holder = subprocess.Popen(
            [
                sys.executable,
                "-c",
                "import sys, time; from conebot._lock import ProcessLock; "
                "from conebot._lock import port_lock_path; "
                f"ProcessLock(port_lock_path({b.port!r}), 'x'); "
                "print('held', flush=True); time.sleep(60)",
            ],
            env={**os.environ, "PYTHONPATH": str(SRC)},
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
            r = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "conebot",
                    "arm",
                    "status",
                    "--cell",
                    "compact",
                    "--driver",
                    "dynamixel",
                    "--port",
                    b.port,
                ],
                env={**os.environ, "PYTHONPATH": str(SRC)},
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert r.returncode == 2
            assert f"serial port {b.port} is held by process {holder.pid}" in r.stderr
        finally:
            holder.kill()
            holder.wait()
        ProcessLock(port_lock_path(b.port), "x").release()  # free again once the holder died


def test_ctrl_c_during_a_run_brakes_the_arm_and_exits_130(tmp_path: Path) -> None:
    """A real SIGINT to a real `conebot run` on the MuJoCo twin at real time: a controlled stop
    (the report says stopped), not a process killed with the arm moving."""
    pytest.importorskip("mujoco")
    import signal

    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "conebot",
            "run",
            "vanilla",
            "chocolate",
            "--cell",
            "compact",
            "--driver",
            "mujoco",
            "--json",
        ],
        env={**os.environ, "PYTHONPATH": str(SRC)},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert p.stderr is not None
    assert p.stderr.readline().startswith("run: streaming")  # planned, connected, moving
    time.sleep(0.5)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    if p.returncode == 0:
        pytest.skip("the run was over before the signal (a fast machine)")
    assert p.returncode == 130, err
    d = json.loads(out)
    assert d["outcome"] == "stopped" and d["reason"] == "stopped by the operator"
    assert d["measured_cycle_s"] < d["planned_cycle_s"]
