"""ROS 2 messages of a fixed layout packed as CDR in microseconds, for the flight recorder.

A control cycle writes a ``sensor_msgs/JointState`` or two and a ``tf2_msgs/TFMessage``
whose strings and array lengths never change: only the stamp and the numbers do. Their CDR
bytes (little-endian XCDR1, the encoding ROS 2 and MCAP's ``cdr`` use) are therefore one
template with the numbers at fixed offsets, laid out once (alignment included) and filled
with ``struct.pack_into`` per message — some 30× faster than a general serializer (the
benchmark ``benchmarks/bench_recorder.py`` measures both), and byte for byte what ``rosbags``
serializes (``tests/robot/test_cdr.py`` checks that on seeded random messages).

Layout rules (OMG XCDR1 as ROS 2 uses it): a 4-byte encapsulation header ``00 01 00 00``;
every primitive aligned to its own size, counted from after the header; a string is a
``uint32`` length including the terminating NUL, then its bytes and the NUL; a sequence is a
``uint32`` count, then its elements.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from conebot.errors import InputError

HEADER = b"\x00\x01\x00\x00"
"""CDR little-endian encapsulation (``CDR_LE``)."""
NS = 1_000_000_000


class Layout:
    """A CDR message being laid out: constants written now, numbers reserved at offsets."""

    def __init__(self) -> None:
        self.buf = bytearray()

    def _align(self, n: int) -> None:
        self.buf += b"\x00" * (-len(self.buf) % n)

    def reserve(self, fmt: str, align: int) -> int:
        """Reserve room for ``struct`` format ``fmt`` (little-endian) aligned to ``align``;
        returns its offset in the message (after the encapsulation header)."""
        self._align(align)
        at = len(self.buf)
        self.buf += b"\x00" * struct.calcsize("<" + fmt)
        return at + len(HEADER)

    def uint32(self, v: int) -> None:
        """A constant ``uint32`` (a count)."""
        self._align(4)
        self.buf += struct.pack("<I", v)

    def string(self, s: str) -> None:
        """A constant string."""
        raw = s.encode("utf-8") + b"\x00"
        self.uint32(len(raw))
        self.buf += raw

    def template(self) -> bytes:
        """The message's bytes, header first, numbers zero."""
        return HEADER + bytes(self.buf)


def stamp(ns: int) -> tuple[int, int]:
    """``builtin_interfaces/Time`` (sec, nanosec) of a time in nanoseconds since the epoch."""
    return ns // NS, ns % NS


class JointStatePacker:
    """``sensor_msgs/JointState`` with fixed joint names and array lengths.

    Args:
        names: Joint names.
        lengths: Entries of position, velocity and effort (each ``len(names)`` or 0).
        frame_id: The header's frame.

    Example:
        >>> p = JointStatePacker(("joint1",), (1, 0, 0))
        >>> len(p.pack(0, (0.5,), (), ()))
        60
    """

    def __init__(
        self, names: Sequence[str], lengths: tuple[int, int, int], frame_id: str = ""
    ) -> None:
        if any(n not in (0, len(names)) for n in lengths):
            raise InputError.invalid("lengths", lengths, f"each 0 or {len(names)}", "argument")
        lay = Layout()
        self.at_stamp = lay.reserve("iI", 4)
        lay.string(frame_id)
        lay.uint32(len(names))
        for name in names:
            lay.string(name)
        self.at: list[tuple[int, struct.Struct]] = []
        for n in lengths:
            lay.uint32(n)
            self.at.append((lay.reserve(f"{n}d", 8) if n else 0, struct.Struct(f"<{n}d")))
        self.lengths = lengths
        self.template = lay.template()

    def pack(
        self, ns: int, position: Sequence[float], velocity: Sequence[float], effort: Sequence[float]
    ) -> bytes:
        """The message stamped ``ns`` [ns since the epoch] (arrays of the packer's lengths)."""
        buf = bytearray(self.template)
        struct.pack_into("<iI", buf, self.at_stamp, ns // NS, ns % NS)
        for (at, st), values, n in zip(
            self.at, (position, velocity, effort), self.lengths, strict=True
        ):
            if n:
                st.pack_into(buf, at, *values)
        return bytes(buf)


class TransformsPacker:
    """``tf2_msgs/TFMessage`` with fixed (parent, child) frames; each transform one stamp,
    a translation (x, y, z) [m] and a rotation quaternion (x, y, z, w).

    Args:
        frames: (parent frame, child frame) of each transform.

    Example:
        >>> p = TransformsPacker([("base_link", "link1")])
        >>> len(p.pack(0, [(0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0)]))
        100
    """

    def __init__(self, frames: Sequence[tuple[str, str]]) -> None:
        lay = Layout()
        lay.uint32(len(frames))
        self.at: list[tuple[int, int]] = []
        for parent, child in frames:
            t = lay.reserve("iI", 4)
            lay.string(parent)
            lay.string(child)
            self.at.append((t, lay.reserve("7d", 8)))
        self.template = lay.template()
        self._pose = struct.Struct("<7d")

    def pack(self, ns: int, poses: Sequence[Sequence[float]]) -> bytes:
        """The message, every transform stamped ``ns``; ``poses`` one 7-tuple per frame."""
        buf = bytearray(self.template)
        sec, nsec = ns // NS, ns % NS
        for (t, p), pose in zip(self.at, poses, strict=True):
            struct.pack_into("<iI", buf, t, sec, nsec)
            self._pose.pack_into(buf, p, *pose)
        return bytes(buf)
