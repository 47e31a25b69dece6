"""conebot sweep safety|layout: files, replay commands that reproduce a scenario, errors.

(``sweep layout`` end to end runs on the Dask cluster of tests/sweep/test_execution.py.)
"""

from __future__ import annotations

import csv
import json
import shlex
import socket
from pathlib import Path

import pytest

from tests.helpers import run


def test_safety_sweep_writes_its_results_and_replays_a_scenario(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = tmp_path / "s"
    code, text, _ = run(
        capsys,
        "sweep",
        "safety",
        "--cell",
        "compact",
        "--orders",
        "mango",
        "--scenarios",
        "3",
        "--people",
        "1",
        "--seed",
        "4",
        "--workers",
        "1",
        "--out",
        str(out),
    )
    assert code == 0, text
    assert "no violation" in text and "orders/hour" in text
    for f in (
        "scenarios.csv",
        "summary.json",
        "delay_cdf.png",
        "stops.png",
        "margins.png",
        "stop_points.png",
    ):
        assert (out / f).stat().st_size > 0, f
    summary = json.loads((out / "summary.json").read_text())
    rows = list(csv.DictReader((out / "scenarios.csv").open()))
    assert summary["scenarios"] == len(rows) == 3 and summary["violations"] == []
    # --replay 2 gives scenario 2's row again, and its `conebot order … --track` command
    # (one person: exact) reproduces the monitored cycle
    code, text, _ = run(
        capsys,
        "sweep",
        "safety",
        "--cell",
        "compact",
        "--orders",
        "mango",
        "--people",
        "1",
        "--seed",
        "4",
        "--replay",
        "2",
        "--out",
        str(out),
        "--json",
    )
    assert code == 0
    rep = json.loads(text)
    assert repr(rep["cycle_s"]) == rows[2]["cycle_s"] and rep["stops"] == int(rows[2]["stops"])
    order_cmd = shlex.split(rep["replay"][1])
    assert order_cmd[:2] == ["conebot", "order"]
    code, text, err = run(capsys, *order_cmd[1:], "--json")
    assert code == 0, err
    assert json.loads(text)["safe_cycle_time_s"] == rep["cycle_s"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["safety", "--scenarios", "0"], "--scenarios 0: allowed: 1.."),
        (["safety", "--scenarios", "-3"], "--scenarios -3: allowed: 1.."),
        (["safety", "--people", "-1"], "--people -1: allowed: 0.."),
        (["safety", "--orders", "pistachio"], "unknown flavor 'pistachio'"),
        (["safety", "--orders", "all", "--orders", "mango"], "--orders all cannot be combined"),
        (["safety", "--workers", "2", "--dask", "local"], "--dask and --workers exclude"),
        (["layout", "--budget", "4"], "--budget 4: allowed: ≥ 5"),
        (["layout", "--span", "0.1,0.1"], "DX,DY,DZ"),
    ],
)
def test_bad_input_exits_2_with_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, argv: list[str], message: str
) -> None:
    code, _, err = run(capsys, "sweep", *argv, "--cell", "default", "--out", str(tmp_path))
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1


def test_an_unreachable_dask_address_fails_clearly(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    pytest.importorskip("distributed")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code, _, err = run(
        capsys,
        "sweep",
        "safety",
        "--cell",
        "default",
        "--orders",
        "mango",
        "--scenarios",
        "2",
        "--dask",
        f"tcp://127.0.0.1:{port}",
        "--dask-timeout",
        "1",
        "--out",
        str(tmp_path),
    )
    assert code == 1
    assert f"cannot reach the Dask scheduler at 'tcp://127.0.0.1:{port}' within 1 s" in err


def test_ctrl_c_writes_partial_results(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C after two scenarios (KeyboardInterrupt from the progress callback, as Ctrl-C
    raises it in the main process): exit 130, the two rows and a summary marked interrupted."""
    import conebot.sweep as sweep

    real = sweep.safety_sweep

    def interrupted_after_two(*args, on_done=None, **kw):  # type: ignore[no-untyped-def]
        count = []

        def tick(n: int) -> None:
            count.append(n)
            if on_done is not None:
                on_done(n)
            if len(count) == 2:
                raise KeyboardInterrupt

        return real(*args, on_done=tick, chunk=1, **kw)

    monkeypatch.setattr(sweep, "safety_sweep", interrupted_after_two)
    out = tmp_path / "c"
    code, text, _ = run(
        capsys,
        "sweep",
        "safety",
        "--cell",
        "default",
        "--orders",
        "mango",
        "--scenarios",
        "50",
        "--people",
        "1",
        "--workers",
        "1",
        "--no-plots",
        "--out",
        str(out),
    )
    assert code == 130
    assert "interrupted after 2 of 50 scenarios" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["scenarios"] == 2
    assert len(list(csv.DictReader((out / "scenarios.csv").open()))) == 2
