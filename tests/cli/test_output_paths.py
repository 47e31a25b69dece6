"""Output paths on the command line never harm what they point at.

Every command that writes a file, onto what a user (or an adversary) may have put there: a
symbolic link (written through; the link stays), a chain of links, a dangling link (its
target is made), a FIFO with a reader (the content arrives; still a FIFO), a FIFO without one
(refused after a bounded wait, exit 2), a character device like /dev/full (exit 2 "no space
left on device"; still a device), a directory (exit 2). Device nodes, FIFOs and links are
made here in tmp_path, never on the machine's /dev: before the fix, writing to /dev/full as
root replaced it with a regular file.
"""

from __future__ import annotations

import contextlib
import io
import os
import pwd
import stat
import tempfile
import threading
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from conebot import _files
from conebot.cli import main
from tests.helpers import run


def needs_viz() -> None:
    pytest.importorskip("matplotlib")


# (name, argv for an output path, file suffix, first bytes of the content, a requirement)
WRITERS: list[tuple[str, Callable[[str], list[str]], str, bytes, Callable[[], None] | None]] = [
    (
        "export trajectory",
        lambda p: ["export", "trajectory", "vanilla", "--cell", "compact", "-o", p],
        ".yaml",
        b"header:",
        None,
    ),
    (
        "export urdf",
        lambda p: ["export", "urdf", "--cell", "compact", "-o", p],
        ".urdf",
        b"<?xml",
        None,
    ),
    (
        "export mjcf",
        lambda p: ["export", "mjcf", "--cell", "compact", "-o", p],
        ".xml",
        b"<mujoco",
        None,
    ),
    (
        "export srdf",
        lambda p: ["export", "srdf", "--cell", "compact", "-o", p],
        ".srdf",
        b"<?xml",
        None,
    ),
    (
        "order --csv",
        lambda p: ["order", "vanilla", "--cell", "compact", "--csv", p],
        ".csv",
        b"t,",
        None,
    ),
    (
        "order --plot",
        lambda p: ["order", "vanilla", "--cell", "compact", "--plot", p],
        ".png",
        b"\x89PNG",
        needs_viz,
    ),
]


@pytest.fixture(params=WRITERS, ids=[w[0] for w in WRITERS])
def writer(request: pytest.FixtureRequest) -> tuple[Callable[[str], list[str]], str, bytes]:
    """One command that writes a file: (argv for a path, suffix, first bytes of its content)."""
    _, argv, suffix, head, needs = request.param
    if needs is not None:
        needs()
    return argv, suffix, head


Writer = tuple[Callable[[str], list[str]], str, bytes]


def one_error_line(err: str, path: Path, why: str) -> None:
    assert len(err.strip().splitlines()) == 1, err
    assert f"{path}: {why}" in err or f"{path} {why}" in err, err


def test_a_chain_of_links_is_written_through(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, writer: Writer
) -> None:
    argv, suffix, head = writer
    real = tmp_path / "data" / f"real{suffix}"
    real.parent.mkdir()
    real.write_text("old")
    (tmp_path / f"link{suffix}").symlink_to(real)
    chain = tmp_path / f"chain{suffix}"
    chain.symlink_to(f"link{suffix}")
    code, _, err = run(capsys, *argv(str(chain)))
    assert code == 0, err
    assert chain.is_symlink() and (tmp_path / f"link{suffix}").is_symlink()
    assert real.read_bytes().startswith(head)
    assert sorted(p.name for p in real.parent.iterdir()) == [real.name]  # no temporary left


def test_a_dangling_link_gets_its_target(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, writer: Writer
) -> None:
    argv, suffix, head = writer
    link = tmp_path / f"link{suffix}"
    link.symlink_to(f"made{suffix}")
    code, _, err = run(capsys, *argv(str(link)))
    assert code == 0, err
    assert link.is_symlink() and (tmp_path / f"made{suffix}").read_bytes().startswith(head)


def test_a_fifo_with_a_reader_gets_the_content(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, writer: Writer
) -> None:
    argv, suffix, head = writer
    fifo = tmp_path / f"pipe{suffix}"
    os.mkfifo(fifo)
    got: list[bytes] = []

    def reader() -> None:
        with fifo.open("rb") as f:
            got.append(f.read())

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    code, _, err = run(capsys, *argv(str(fifo)))
    if t.is_alive():  # a failed write never opened it: let the reader go
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
    t.join(timeout=10)
    assert code == 0, err
    assert len(got) == 1 and got[0].startswith(head)
    assert stat.S_ISFIFO(fifo.lstat().st_mode)


def test_a_fifo_without_a_reader_is_refused(
    capsys: pytest.CaptureFixture[str],
    tmp_path: Path,
    writer: Writer,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(_files, "FIFO_READER_WAIT_S", 0.1, raising=False)
    argv, suffix, _ = writer
    fifo = tmp_path / f"pipe{suffix}"
    os.mkfifo(fifo)
    code, _, err = run(capsys, *argv(str(fifo)))
    assert code == 2
    one_error_line(err, fifo, "no reader on FIFO (waited 0.1 s for one)")
    assert stat.S_ISFIFO(fifo.lstat().st_mode)


def test_a_full_device_is_refused_and_stays_a_device(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, writer: Writer
) -> None:
    argv, suffix, _ = writer
    full = tmp_path / f"full{suffix}"
    try:  # a node equivalent to /dev/full, made here
        os.mknod(full, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    except PermissionError:
        pytest.skip("making a device node needs root (CAP_MKNOD) here")
    code, _, err = run(capsys, *argv(str(full)))
    assert code == 2
    one_error_line(err, full, "no space left on device")
    assert stat.S_ISCHR(full.lstat().st_mode) and full.lstat().st_rdev == os.makedev(1, 7)


def test_a_directory_is_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, writer: Writer
) -> None:
    argv, suffix, _ = writer
    folder = tmp_path / f"dir{suffix}"
    folder.mkdir()
    code, _, err = run(capsys, *argv(str(folder)))
    assert code == 2
    one_error_line(err, folder, "is a directory")
    assert folder.is_dir() and list(folder.iterdir()) == []


# --- as a normal user ------------------------------------------------------------------------


@contextlib.contextmanager
def shared_folder() -> Iterator[Path]:
    """A folder outside pytest's private tmp_path, so another user can reach into it."""
    folder = Path(tempfile.mkdtemp(prefix="conebot-users-"))
    try:
        folder.chmod(0o755)
        yield folder
    finally:
        import shutil

        shutil.rmtree(folder, ignore_errors=True)


def run_as(user: pwd.struct_passwd, argv: list[str]) -> tuple[int, str]:
    """Run the command line in a forked child that dropped to ``user``: (exit code, stderr).

    A fork, not a new interpreter: the interpreter may live where that user cannot read
    (here /root/.pyenv), and the modules are already loaded.
    """
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        code, err = 99, ""
        try:
            os.close(r)
            os.setgroups([])
            os.setgid(user.pw_gid)
            os.setuid(user.pw_uid)
            stderr = io.StringIO()
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
                code = main(argv)
            err = stderr.getvalue()
        except BaseException:  # reported to the parent
            err = traceback.format_exc()
        finally:
            os.write(w, f"{code}\n{err}".encode())
            os._exit(0)
    os.close(w)
    data = b""
    while chunk := os.read(r, 65536):
        data += chunk
    os.close(r)
    os.waitpid(pid, 0)
    code, _, err = data.decode().partition("\n")
    return int(code), err


def test_a_normal_user_cannot_write_through_a_link_to_a_file_of_root() -> None:
    """As ``nobody``: a link in nobody's own folder to a file root owns (0644, in a folder only
    root may write). Before the fix the link was replaced by nobody's file, exit 0; now the
    file's own permission decides: exit 2, the link and root's file as they were."""
    if os.geteuid() != 0:
        pytest.skip("dropping to another user needs root")
    try:
        nobody = pwd.getpwnam("nobody")
    except KeyError:
        pytest.skip("this machine has no user 'nobody'")
    with shared_folder() as top:
        roots, theirs = top / "root-only", top / "nobody"
        roots.mkdir(mode=0o755)
        theirs.mkdir(mode=0o755)
        os.chown(theirs, nobody.pw_uid, nobody.pw_gid)
        report = roots / "report.urdf"
        report.write_text("root's")
        report.chmod(0o644)
        link = theirs / "out.urdf"
        link.symlink_to(report)
        os.lchown(link, nobody.pw_uid, nobody.pw_gid)
        code, err = run_as(nobody, ["export", "urdf", "--cell", "compact", "-o", str(link)])
        assert code == 2, err
        one_error_line(err, link, f"(a link to {report}): cannot write (Permission denied)")
        assert link.is_symlink() and report.read_text() == "root's"
        assert sorted(p.name for p in theirs.iterdir()) == ["out.urdf"]
        new = theirs / "new.urdf"  # and what nobody may write, nobody writes
        code, err = run_as(nobody, ["export", "urdf", "--cell", "compact", "-o", str(new)])
        assert code == 0, err
        assert new.stat().st_uid == nobody.pw_uid and new.read_text().startswith("<?xml")
