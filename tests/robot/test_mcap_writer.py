"""The recorder's MCAP writer thread, read back with ``mcap``'s own reader: every message in
the order added, bytes and times as given (payloads built later too), and a write that fails
on the thread reported to the adding thread, never lost."""

from __future__ import annotations

import errno
import io
import threading
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap")
from mcap.reader import make_reader

from conebot.config import load_cell
from conebot.errors import InputError
from conebot.robot.loop_recording import LoopRecording
from conebot.robot.mcap_writer import CHUNK_BYTES, McapFile, make_bytes
from conebot.robot.recorder import FlightRecorder


def _open(stream: io.BytesIO) -> tuple[McapFile, int]:
    out = McapFile(stream, "test")
    channel = out.mcap.register_channel("/x", "json", 0)
    out.start()
    return out, channel


def test_messages_come_back_in_order_as_given_across_chunks() -> None:
    stream = io.BytesIO()
    out, ch = _open(stream)
    rng = np.random.default_rng(7)
    sent = []
    for k in range(4000):  # ~40 bytes of noise each: several 256 KiB chunks
        data = rng.bytes(int(rng.integers(1, 200)))
        sent.append((1_000 + 10 * k, data))
        out.add(ch, 1_000 + 10 * k, make_bytes(bytearray, data) if k % 3 == 0 else data)
    assert threading.active_count() >= 2  # the writer runs beside this thread
    out.finish()
    stream.seek(0)
    reader = make_reader(stream)
    got = [
        (m.log_time, m.publish_time, m.data)
        for _, _, m in reader.iter_messages(log_time_order=False)
    ]
    assert got == [(ns, ns, data) for ns, data in sent]
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 4000
    assert len(summary.chunk_indexes) >= len(stream.getvalue()) // CHUNK_BYTES


class FullDisk(io.BytesIO):
    """A file that takes ``room`` bytes, then fails as a full disk does."""

    def __init__(self, room: int) -> None:
        super().__init__()
        self.room = room

    def write(self, b: object) -> int:
        data = bytes(b)  # type: ignore[call-overload]
        if self.tell() + len(data) > self.room:
            raise OSError(errno.ENOSPC, "No space left on device")
        return super().write(data)


def test_a_write_failing_on_the_thread_is_raised_by_add_and_finish() -> None:
    out, ch = _open(FullDisk(64 * 1024))
    with pytest.raises(OSError, match="No space left on device"):
        for k in range(200_000):  # a chunk is written (and fails) long before the end
            out.add(ch, k, b"x" * 64)
            if k % 1000 == 0:
                threading.Event().wait(0.01)  # let the writer catch up
    assert isinstance(out.error, OSError)
    with pytest.raises(OSError, match="No space left on device"):
        out.finish()


class FullAfterHeader:
    """The recorder's file once the disk fills: small records pass, a chunk fails."""

    def __init__(self, real: io.BufferedWriter) -> None:
        self.real = real

    def write(self, b: bytes) -> int:
        if len(b) > 1000:
            raise OSError(errno.ENOSPC, "No space left on device")
        return self.real.write(b)

    def __getattr__(self, name: str) -> object:
        return getattr(self.real, name)


def test_a_recorder_on_a_full_disk_stops_recording_and_leaves_no_file(tmp_path: Path) -> None:
    path = tmp_path / "full.mcap"
    rec = FlightRecorder(path, load_cell("compact"))
    hooks = LoopRecording(rec, 0.01)
    w = rec._out.mcap
    w._Writer__stream = FullAfterHeader(w._Writer__stream)  # type: ignore[attr-defined]
    state = type("State", (), {"q": np.zeros(4), "qd": np.zeros(4), "effort": None, "faults": ()})()
    for k in range(20_000):
        hooks.on_read(k * 0.01, state, np.zeros(4))
        if hooks.failed:
            break
        if k % 500 == 0:
            threading.Event().wait(0.01)
    assert hooks.failed.startswith(f"{path}: recording stopped (")
    assert "No space left on device" in hooks.failed
    with pytest.raises(InputError, match=f"(?i)^{path}: .*no space left on device$"):
        rec.close()
    assert list(tmp_path.iterdir()) == []  # no half file, no temporary
