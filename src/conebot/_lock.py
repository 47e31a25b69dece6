"""Exclusive locks held by a process for as long as it lives: one controller per arm.

A lock is an ``flock`` on a small file that names its holder (process id and command line),
so a second process that is refused can say who holds it. The kernel drops the lock when
the holder exits, however it exits (a SIGKILL included): no stale lock survives a crash.
"""

from __future__ import annotations

import fcntl
import os
import sys
import tempfile
from pathlib import Path

from conebot.errors import ConebotError, LockedError

__all__ = ["LockedError", "ProcessLock", "port_lock_path"]


class ProcessLock:
    """An exclusive lock on ``path`` (created if missing), taken at once or refused.

    Args:
        path: The lock file.
        what: What it guards, in words, for the refusal's message.

    Raises:
        LockedError: Another process holds it.
        ConebotError: The lock file cannot be created (naming it and why).

    Example:
        >>> import tempfile, os
        >>> p = os.path.join(tempfile.mkdtemp(), "x.lock")
        >>> a = ProcessLock(p, "x")
        >>> try:
        ...     ProcessLock(p, "x")
        ... except LockedError as e:
        ...     "held by process" in str(e)
        True
        >>> a.release()
    """

    def __init__(self, path: str | Path, what: str) -> None:
        self.path, self.what = Path(path), what
        try:
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ConebotError(
                f"cannot create the lock file {self.path} for {what}: {exc.strerror}"
            ) from None
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.pread(self._fd, 4096, 0).decode("utf-8", "replace").strip()
            os.close(self._fd)
            raise LockedError(what, holder) from None
        me = f"process {os.getpid()} ({' '.join(['conebot', *sys.argv[1:]])[:200]})"
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, me.encode("utf-8", "replace"), 0)

    def release(self) -> None:
        """Let go of the lock (idempotent; exiting does it too)."""
        if self._fd >= 0:
            os.ftruncate(self._fd, 0)
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = -1


def port_lock_path(port: str) -> Path:
    """The lock file guarding a serial port: in the temp folder, named by the port's real path
    (a link to the port and the port itself share it).

    Example:
        >>> port_lock_path("/dev/ttyUSB0").name
        'conebot-port-dev_ttyUSB0.lock'
    """
    real = os.path.realpath(port)
    name = "".join(c if c.isalnum() else "_" for c in real).strip("_")[:120]
    return Path(tempfile.gettempdir()) / f"conebot-port-{name}.lock"
