"""A real Ctrl-C: SIGINT to a real ``conebot sweep safety`` process on a process pool.

Exit 130, and what finished is written (scenarios.csv, summary.json saying "interrupted after
N of M scenarios"), also when the signal comes before the first task finished (while the
orders are still being planned: it used to end with exit 1 and "interrupted after 0 of 1
tasks", writing nothing). The progress bar, shown because stderr is a terminal (a pty), says
when scenarios have finished.
"""

from __future__ import annotations

import csv
import json
import os
import re
import select
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import conebot
from conebot.sweep.output import scenario_columns

pty = pytest.importorskip("pty", reason="needs a pseudo-terminal (POSIX)")
fcntl = pytest.importorskip("fcntl", reason="needs POSIX terminals")
termios = pytest.importorskip("termios", reason="needs POSIX terminals")

WAIT_S = 300.0
"""Most a test waits for the sweep to reach the point where it sends the signal [s]."""
SCENARIOS = 2000


def start(out: Path, log: Path) -> tuple[subprocess.Popen[bytes], int]:
    """``conebot sweep safety`` on two workers, stderr on a pty (so tqdm draws its bar)."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # 0 columns: no bar
    src = str(Path(conebot.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([src, os.environ.get("PYTHONPATH", "")])}
    cmd = [
        sys.executable,
        "-m",
        "conebot",
        "sweep",
        "safety",
        "--cell",
        "compact",
        "--orders",
        "mango",
        "--people",
        "1",
        "--workers",
        "2",
        "--scenarios",
        str(SCENARIOS),
        "--no-plots",
        "--json",
        "--out",
        str(out),
    ]
    with log.open("wb") as stdout:
        p = subprocess.Popen(
            cmd,
            stdin=subprocess.DEVNULL,
            stdout=stdout,
            stderr=slave,
            env=env,
            start_new_session=True,
        )
    os.close(slave)
    return p, master


def drain(master: int, timeout_s: float) -> bytes:
    """What the pty has within ``timeout_s`` (b"" once the process closed it)."""
    got = b""
    ready, _, _ = select.select([master], [], [], timeout_s)
    if ready:
        try:
            got = os.read(master, 65536)
        except OSError:  # EIO: the other side is closed
            return b""
    return got


def finish(p: subprocess.Popen[bytes], master: int) -> tuple[int, str]:
    """Wait for the exit (reading the pty so the process never blocks on it)."""
    err = b""
    deadline = time.monotonic() + WAIT_S
    while p.poll() is None and time.monotonic() < deadline:
        err += drain(master, 0.1)
    code = p.wait(timeout=5)
    os.close(master)
    return code, err.decode("utf-8", "replace")


def results(out: Path, log: Path) -> tuple[dict[str, object], list[dict[str, str]], list[str]]:
    """The JSON printed, the rows of scenarios.csv and its header."""
    printed = json.loads(log.read_text())
    assert json.loads((out / "summary.json").read_text())["interruption"] == printed["interruption"]
    with (out / "scenarios.csv").open() as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    return printed, rows, list(reader.fieldnames or [])


Running = tuple[subprocess.Popen[bytes], int, Path, Path]
"""The process, the pty's master side, the --out folder and the file with its stdout."""


@pytest.fixture
def sweep(tmp_path: Path) -> Iterator[Running]:
    """Start the sweep; kill it at the end if a failed test left it running."""
    out, log = tmp_path / "out", tmp_path / "stdout.json"
    p, master = start(out, log)
    yield p, master, out, log
    if p.poll() is None:
        p.kill()
        p.wait()


def test_sigint_before_the_first_task_finished_exits_130_and_writes_the_summary(
    sweep: Running,
) -> None:
    p, master, out, log = sweep
    deadline = time.monotonic() + WAIT_S
    while not out.is_dir():  # the folder is made just before the orders are planned
        assert p.poll() is None and time.monotonic() < deadline, "the sweep never started"
        drain(master, 0.005)
    os.kill(p.pid, signal.SIGINT)
    code, err = finish(p, master)
    assert code == 130, err
    printed, rows, header = results(out, log)
    assert printed["interrupted"] is True and printed["scenarios"] == 0 and rows == []
    assert str(printed["interruption"]).startswith(f"interrupted after 0 of {SCENARIOS} scenarios")
    assert header == scenario_columns()  # the file is there, with its header


def test_sigint_after_some_scenarios_exits_130_and_writes_what_finished(
    sweep: Running,
) -> None:
    p, master, out, log = sweep
    seen, err = 0, b""
    deadline = time.monotonic() + WAIT_S
    while seen == 0:  # the bar: "scenarios:   2%|▎   | 50/2000 [...]"
        assert p.poll() is None and time.monotonic() < deadline, err.decode(errors="replace")
        err += drain(master, 0.05)
        seen = max((int(n) for n in re.findall(rb"scenarios:[^\r\n]*?\| *(\d+)/", err)), default=0)
    os.kill(p.pid, signal.SIGINT)
    code, rest = finish(p, master)
    assert code == 130, rest
    printed, rows, _ = results(out, log)
    n = printed["scenarios"]
    assert isinstance(n, int) and seen <= n < SCENARIOS and len(rows) == n
    assert printed["interrupted"] is True
    assert printed["interruption"] == f"interrupted after {n} of {SCENARIOS} scenarios"
    assert sorted(int(r["index"]) for r in rows) == sorted({int(r["index"]) for r in rows})
