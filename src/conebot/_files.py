"""Where conebot's output bytes go: every file it writes is whole, and nothing else is harmed.

:func:`atomic_path` is the one door for output. It looks at what the path is *before* the
writer runs, following symbolic links: a regular file (or nothing yet) is written to a
temporary sibling and renamed into place only when the writer finished without an error,
keeping an existing file's permissions; a character device or a FIFO is never renamed over,
it gets the finished content copied into it (a FIFO's reader is waited for at most
:data:`FIFO_READER_WAIT_S`); a directory, a socket or a block device is refused. Every refusal
is an :class:`~conebot.errors.OutputError` naming the path and why, and no temporary file is
left behind.

Each case in full: ``docs/internals.md``, "Writing files".
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from conebot.errors import OutputError

_UMASK = os.umask(0o022)
os.umask(_UMASK)  # read once: new files get the permissions an ordinary open() would give

FIFO_READER_WAIT_S = 2.0
"""How long output for a FIFO waits for a reader to open it before it is refused [s]."""
_FIFO_POLL_S = 0.02
_COPY_CHUNK = 1 << 20
_STREAM_FLAGS = os.O_WRONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC
"""Opening a device or FIFO: never create, never truncate, never wait in open() itself."""


@dataclass(frozen=True, slots=True)
class _Destination:
    """What a path leads to: a ``file`` to replace at ``target``, or a ``stream`` to write
    into; ``via`` is ``target`` when links lead elsewhere (for messages), else None."""

    kind: str
    target: Path
    existing: os.stat_result | None
    via: Path | None


def _reason(exc: OSError) -> str:
    """Why an OSError stopped the output, in the words a user needs."""
    if exc.errno == errno.ENOSPC:
        return "no space left on device"
    if exc.errno == errno.EPIPE:
        return "the reader closed the FIFO before everything was written"
    return f"cannot write ({exc.strerror or exc})"


def file_kind(mode: int) -> str:
    """What a file of this ``st_mode`` is, in words ("a directory", "a FIFO", …).

    Example:
        >>> file_kind(os.stat(".").st_mode)
        'a directory'
    """
    for test, words in (
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISLNK, "a symbolic link"),
    ):
        if test(mode):
            return words
    return "a special file"


def _refusal(mode: int) -> str | None:
    """Why a path of this file type is refused, or None when conebot writes to it."""
    if stat.S_ISREG(mode) or stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
        return None
    if stat.S_ISBLK(mode):
        return "is a block device (a disk); conebot does not write to disks"
    if stat.S_ISDIR(mode):
        return "is a directory"
    return f"is {file_kind(mode)}; output goes to a file, a character device or a FIFO"


def _destination(p: Path) -> _Destination:
    """Where output for ``p`` would go, before anything is written.

    Raises:
        OutputError: When ``p`` is a directory, socket or block device, an existing file this
            process may not write, or cannot be looked up (names the path and why).
    """
    target = Path(os.path.realpath(p))
    via = target if str(target) != os.path.abspath(p) else None
    try:
        st = os.stat(p)  # follows links, /dev/stdout's /proc links included
    except FileNotFoundError:  # nothing there yet, or a dangling link: its target is created
        return _Destination("file", target, None, via)
    except OSError as exc:
        raise OutputError(p, _reason(exc), via) from None
    why = _refusal(st.st_mode)
    if why is not None:
        raise OutputError(p, why, via)
    if not stat.S_ISREG(st.st_mode):
        return _Destination("stream", p, st, via)
    try:  # the file's own permission (and the kernel's rules on links) must allow writing
        os.close(os.open(p, _STREAM_FLAGS))
    except OSError as exc:
        raise OutputError(p, _reason(exc), via) from None
    return _Destination("file", target, st, via)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path for a writer; on success put its content at ``path``.

    A regular file (or a new one) is replaced atomically; a device or FIFO gets the content
    written into it; see the module's description. The temporary name keeps the suffix
    (writers that pick a format by suffix still work).

    Raises:
        OutputError: When ``path`` cannot take the output: a missing or unwritable folder, a
            directory, a socket, a block device, a FIFO without a reader, a full device (an
            :class:`~conebot.errors.InputError`, naming the path and why).

    Example:
        >>> import tempfile, pathlib
        >>> target = pathlib.Path(tempfile.mkdtemp()) / "out.txt"
        >>> with atomic_path(target) as tmp:
        ...     _ = tmp.write_text("whole")
        >>> target.read_text()
        'whole'
    """
    p = Path(path)
    dest = _destination(p)
    stream = dest.kind == "stream"  # the content waits in a private file, not beside it
    near = p if stream else dest.target  # named after the file it becomes; the suffix given
    folder = Path(tempfile.gettempdir()) if stream else near.parent
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{near.name}.", suffix=p.suffix, dir=folder)
    except OSError as exc:
        raise OutputError(p, _reason(exc), dest.via) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        if not stream:
            _take_permissions(tmp, dest.existing)
        yield tmp
        if stream:
            _write_stream(p, dest.existing, tmp)
        else:
            os.replace(tmp, dest.target)
    except OSError as exc:
        raise OutputError(p, _reason(exc), dest.via) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _take_permissions(tmp: Path, existing: os.stat_result | None) -> None:
    """A new file gets what open() would give; a replaced one keeps its bits and owner."""
    if existing is None:
        os.chmod(tmp, 0o666 & ~_UMASK)
        return
    with contextlib.suppress(PermissionError):  # only root (or the owner's group) may
        os.chown(tmp, existing.st_uid, existing.st_gid)
    os.chmod(tmp, stat.S_IMODE(existing.st_mode) & 0o777)  # not setuid/setgid/sticky


def _open_stream(path: Path, existing: os.stat_result | None) -> int:
    """Open a device or FIFO for writing; a FIFO waits a bounded time for its reader."""
    deadline = time.monotonic() + FIFO_READER_WAIT_S
    while True:
        try:
            fd = os.open(path, _STREAM_FLAGS)
            break
        except OSError as exc:
            fifo = existing is not None and stat.S_ISFIFO(existing.st_mode)
            if exc.errno != errno.ENXIO or not fifo:
                raise
            if time.monotonic() >= deadline:
                raise OutputError(
                    path, f"no reader on FIFO (waited {FIFO_READER_WAIT_S:g} s for one)"
                ) from None
            time.sleep(_FIFO_POLL_S)
    os.set_blocking(fd, True)  # the reader is there: writes wait for it as a pipe's do
    return fd


def _write_stream(path: Path, existing: os.stat_result | None, tmp: Path) -> None:
    """Copy the finished temporary file into the device or FIFO at ``path``."""
    fd = _open_stream(path, existing)
    try:
        with tmp.open("rb") as src:
            while chunk := src.read(_COPY_CHUNK):
                view = memoryview(chunk)
                while view:
                    view = view[os.write(fd, view) :]
    finally:
        os.close(fd)
