"""Process locks (conebot._lock): a second taker is refused and told who holds the lock, a
release or the holder's death (SIGKILL included) frees it, and a lock file that cannot be
created is a ConebotError naming it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from conebot._lock import ProcessLock, port_lock_path
from conebot.errors import ConebotError, LockedError

SRC = Path(__file__).parents[1] / "src"
HOLDER = """
import sys
from conebot._lock import ProcessLock
lock = ProcessLock(sys.argv[1], "the test arm")
print("held", flush=True)
sys.stdin.read()  # until the test closes our stdin, or kills us
"""


def test_a_second_taker_is_refused_until_the_lock_is_released(tmp_path: Path) -> None:
    path = tmp_path / "arm.lock"
    a = ProcessLock(path, "the arm")
    with pytest.raises(LockedError, match=rf"^the arm is held by process {os.getpid()} ") as e:
        ProcessLock(path, "the arm")
    assert e.value.what == "the arm" and e.value.holder.startswith(f"process {os.getpid()} (")
    a.release()
    a.release()  # idempotent
    ProcessLock(path, "the arm").release()
    assert path.read_text("utf-8") == ""  # a released lock names nobody


def test_the_holder_s_death_frees_the_lock(tmp_path: Path) -> None:
    path = tmp_path / "arm.lock"
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]),
    }
    child = subprocess.Popen(
        [sys.executable, "-c", HOLDER, str(path)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        env=env,
    )
    try:
        assert child.stdout is not None and child.stdout.readline() == b"held\n"
        with pytest.raises(LockedError, match=rf"held by process {child.pid} \(conebot "):
            ProcessLock(path, "the test arm")
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    ProcessLock(path, "the test arm").release()  # the kernel let go with the process


def test_a_lock_file_that_cannot_be_created_names_itself(tmp_path: Path) -> None:
    bad = tmp_path / "no-such-dir" / "arm.lock"
    with pytest.raises(
        ConebotError,
        match=r"cannot create the lock file .*arm\.lock for the "
        r"arm: No such file or directory",
    ):
        ProcessLock(bad, "the arm")


def test_a_port_and_a_link_to_it_share_one_lock_file(tmp_path: Path) -> None:
    port = tmp_path / "ttyUSB0"
    port.write_text("", "utf-8")
    link = tmp_path / "by-id-arm"
    link.symlink_to(port)
    assert port_lock_path(str(link)) == port_lock_path(str(port))
    assert port_lock_path(str(port)).name.startswith("conebot-port-")
    assert port_lock_path(str(port)) != port_lock_path(str(tmp_path / "ttyUSB1"))
