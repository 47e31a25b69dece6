"""An MCAP file written off the control thread.

``mcap``'s writer spends some 30 µs of pure Python on each message, and a millisecond or more
compressing and writing a chunk: more than a control cycle should carry. :class:`McapFile`
queues each message (a deque append) and a daemon thread writes them, in order, every
:data:`WAKE_S`, mostly while the loop sleeps between cycles. The thread hands the GIL back
after each message (``time.sleep(0)``): a control thread waking up waits for one message's
write, not for the interpreter's switch interval (5 ms); woken at every message instead, the
thread cost the loop more than writing in the loop did (``benchmarks/bench_recorder.py``).
What the thread could not write (a full disk) is raised by the next :meth:`McapFile.add` and
by :meth:`McapFile.finish`.

Schemas, channels, metadata and attachments are registered before :meth:`McapFile.start`
(``mcap``'s writer is not thread-safe; after the start only the thread touches it).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import IO, Any

CHUNK_BYTES = 256 * 1024
"""MCAP chunk size: what a killed process may lose at most (before compression)."""
WAKE_S = 0.05
"""The writer looks at its queue this often [s] (not at each message: fewer GIL handovers)."""

Payload = bytes | Callable[[], bytes]
"""A message's bytes, or how to make them (built on the writer's thread)."""


class McapFile:
    """An MCAP stream (profile ``ros2``, zstd chunks) fed from any thread.

    Args:
        stream: The open binary file.
        library: Who wrote it (the header's ``library``).
    """

    def __init__(self, stream: IO[bytes], library: str) -> None:
        from mcap.writer import CompressionType, Writer

        self.mcap = Writer(stream, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        """The ``mcap`` writer (register schemas, channels, metadata before :meth:`start`)."""
        self.mcap.start(profile="ros2", library=library)
        self._queue: deque[tuple[int, int, Payload]] = deque()
        self._wake = threading.Event()
        self._stop = False
        self.error: BaseException | None = None
        """What the writer thread failed on, or None."""
        self._thread = threading.Thread(target=self._run, name="conebot-recorder", daemon=True)

    def start(self) -> None:
        """Start the writer thread (messages may be added before: they wait)."""
        self._thread.start()

    def add(self, channel: int, ns: int, data: Payload) -> None:
        """Queue a message on ``channel`` logged and published at ``ns`` [ns].

        Raises:
            OSError: The writer thread could not write an earlier message (its error).
        """
        if self.error is not None:
            raise self.error
        self._queue.append((channel, ns, data))

    def _drain(self, pause: bool = True) -> None:
        while self._queue:
            channel, ns, data = self._queue.popleft()
            self.mcap.add_message(channel, ns, data() if callable(data) else data, ns)
            if pause:
                time.sleep(0)  # hand the GIL to a control thread that waits for it

    def _run(self) -> None:
        try:
            while not self._stop:
                self._wake.wait(WAKE_S)
                self._wake.clear()
                self._drain()
        except BaseException as exc:  # handed to the adding thread
            self.error = exc

    def finish(self) -> None:
        """Write what is queued, then the summary and the footer (the file is whole).

        Raises:
            OSError: What the writer thread, or finishing, failed on.
        """
        self._stop = True
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join()
        if self.error is not None:
            raise self.error
        self._drain(pause=False)
        self.mcap.finish()  # type: ignore[no-untyped-call]

    def queued(self) -> int:
        """Messages waiting for the writer thread."""
        return len(self._queue)


def make_bytes(build: Callable[..., Any], *args: Any) -> Callable[[], bytes]:
    """A payload built later, on the writer's thread: ``bytes(build(*args))``."""
    return lambda: bytes(build(*args))
