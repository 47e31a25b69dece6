"""Output: a file appears whole or not at all; links are written through; devices and FIFOs
are written into, never replaced; everything else is refused naming the path and why."""

from __future__ import annotations

import os
import socket
import stat
import tempfile
import threading
from pathlib import Path

import pytest

from conebot import _files
from conebot._files import atomic_path, file_kind
from conebot.errors import InputError, OutputError


def test_the_file_appears_only_when_the_writer_finished(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_text("old")
    with atomic_path(target) as tmp:
        tmp.write_text("new, whole")
        assert target.read_text() == "old"  # a reader still sees the old file
        assert tmp.parent == target.parent and tmp.suffix == ".csv"
    assert target.read_text() == "new, whole"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]
    mode = target.stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # the permissions an ordinary open() gives


def test_a_failed_writer_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer died")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_an_unwritable_folder_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot write"), atomic_path(tmp_path / "no" / "x.csv"):
        pass


# --- where the bytes go: links, devices, FIFOs, refusals (all made here, in tmp_path) ---------


@pytest.fixture
def scratch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private temporary folder, so a test can see that no temporary file is left."""
    folder = tmp_path / "scratch"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def write(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def char_device(path: Path, minor: int) -> Path:
    """A character device like /dev/full (1, 7) or /dev/null (1, 3), made in tmp_path."""
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, minor))
    except PermissionError:
        pytest.skip("making a device node needs root (CAP_MKNOD) here")
    return path


def read_fifo(path: Path, got: list[bytes]) -> threading.Thread:
    """A reader on the FIFO (it opens as soon as it starts, before any writer)."""

    def reader() -> None:
        with path.open("rb") as f:
            got.append(f.read())

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    return t


def test_a_link_stays_a_link_and_its_target_gets_the_content(tmp_path: Path) -> None:
    target = tmp_path / "data" / "real.csv"
    target.parent.mkdir()
    target.write_text("old")
    target.chmod(0o640)
    (tmp_path / "link.csv").symlink_to(target)
    (tmp_path / "chain.csv").symlink_to("link.csv")  # a chain: chain → link → real
    write(tmp_path / "chain.csv", "new")
    assert (tmp_path / "chain.csv").is_symlink() and (tmp_path / "link.csv").is_symlink()
    assert target.read_text() == "new"
    assert target.stat().st_mode & 0o777 == 0o640  # the file kept its permission bits
    assert sorted(p.name for p in target.parent.iterdir()) == ["real.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chain.csv", "data", "link.csv"]


def test_a_dangling_link_gets_its_target_created(tmp_path: Path) -> None:
    (tmp_path / "link.csv").symlink_to("made.csv")
    write(tmp_path / "link.csv", "new")
    assert (tmp_path / "link.csv").is_symlink() and (tmp_path / "made.csv").read_text() == "new"
    (tmp_path / "nowhere.csv").symlink_to(tmp_path / "missing" / "x.csv")
    with pytest.raises(
        OutputError,
        match=r"nowhere\.csv \(a link to .*missing/x\.csv\): "
        "cannot write",
    ):
        write(tmp_path / "nowhere.csv", "new")
    assert (tmp_path / "nowhere.csv").is_symlink()


def test_a_fifo_is_written_into_not_replaced(tmp_path: Path, scratch: Path) -> None:
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    got: list[bytes] = []
    t = read_fifo(fifo, got)
    write(fifo, "through the pipe")
    t.join(timeout=10)
    assert got == [b"through the pipe"]
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
    assert list(scratch.iterdir()) == []  # the content waited in a private file, now gone


def test_a_writer_that_fails_sends_nothing_into_a_fifo(tmp_path: Path, scratch: Path) -> None:
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    got: list[bytes] = []
    t = read_fifo(fifo, got)
    with pytest.raises(RuntimeError), atomic_path(fifo) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer died")
    os.close(os.open(fifo, os.O_WRONLY))  # let the reader go: it must have seen nothing
    t.join(timeout=10)
    assert got == [b""] and list(scratch.iterdir()) == []


@pytest.mark.skipif(os.geteuid() != 0, reason="giving a file to another owner needs root")
def test_a_replaced_file_keeps_its_owner(tmp_path: Path) -> None:
    target = tmp_path / "theirs.csv"
    target.write_text("old")
    os.chown(target, 65534, 65534)
    write(target, "new")
    st = target.stat()
    assert (st.st_uid, st.st_gid, target.read_text()) == (65534, 65534, "new")


def test_a_fifo_without_a_reader_is_refused_after_a_bounded_wait(
    tmp_path: Path, scratch: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(_files, "FIFO_READER_WAIT_S", 0.2, raising=False)
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    errors: list[BaseException] = []

    def writer() -> None:
        try:
            write(fifo, "nobody reads this")
        except BaseException as exc:  # handed to the test
            errors.append(exc)

    t = threading.Thread(target=writer, daemon=True)
    t.start()
    t.join(timeout=10)
    assert not t.is_alive(), "writing to a FIFO without a reader hung"
    assert len(errors) == 1 and isinstance(errors[0], OutputError)
    assert str(errors[0]) == f"{fifo}: no reader on FIFO (waited 0.2 s for one)"
    assert stat.S_ISFIFO(fifo.lstat().st_mode) and list(scratch.iterdir()) == []


def test_a_full_device_is_refused_and_stays_a_device(tmp_path: Path, scratch: Path) -> None:
    full = char_device(tmp_path / "full", 7)
    with pytest.raises(OutputError, match=r"full: no space left on device$"):
        write(full, "x" * 10_000)
    assert stat.S_ISCHR(full.lstat().st_mode) and full.lstat().st_rdev == os.makedev(1, 7)
    assert list(scratch.iterdir()) == []
    null = char_device(tmp_path / "null", 3)
    (tmp_path / "to-null").symlink_to(null)
    write(tmp_path / "to-null", "gone")  # a device that takes the bytes: written, kept
    assert stat.S_ISCHR(null.lstat().st_mode) and (tmp_path / "to-null").is_symlink()


def test_a_directory_and_a_socket_are_refused(tmp_path: Path) -> None:
    folder = tmp_path / "out.csv"
    folder.mkdir()
    with pytest.raises(OutputError, match=r"out\.csv: is a directory$"):
        write(folder, "x")
    sock_path = tmp_path / "s.csv"
    with socket.socket(socket.AF_UNIX) as sock:
        sock.bind(str(sock_path))
        with pytest.raises(OutputError, match=r"s\.csv: is a socket"):
            write(sock_path, "x")
        assert stat.S_ISSOCK(sock_path.lstat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "s.csv"]
    assert list(folder.iterdir()) == []


def test_file_kind_names_every_kind(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "f")
    assert file_kind((tmp_path / "f").stat().st_mode) == "a FIFO"
    assert file_kind(stat.S_IFBLK) == "a block device" and file_kind(stat.S_IFSOCK) == "a socket"
    assert file_kind(stat.S_IFCHR) == "a character device"
