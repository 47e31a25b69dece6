"""A Dynamixel Protocol 2.0 bus on a pseudo-terminal: servos the real SDK talks to unchanged.

:class:`Bus` opens a pty (``os.openpty``); the SDK's ``PortHandler`` opens the slave's path
(:attr:`Bus.port`) with pyserial like any USB adapter, and a thread on the master side parses
the instruction packets (header ``FF FF FD 00``, byte stuffing, CRC-16) and answers with
status packets, one :class:`Servo` per id.

Written from the ROBOTIS e-manual (Protocol 2.0; the XM430/XM540 control table), not from the
SDK nor from :mod:`conebot.robot.dxl_table`, so the tests compare two readings of the manual:

* instructions: PING, READ, WRITE, REBOOT, SYNC READ, SYNC WRITE (FAST SYNC READ is logged and
  not answered); a unicast packet with a bad CRC gets a CRC error status, as on the bus;
* the control table's rules: EEPROM (below 64) writable only with the torque off, read-only
  registers, goal position within the position limits (data limit error), the operating
  mode's and the watchdog's ranges (data range error);
* hardware error status (70): an injected error sets the alert bit (0x80) of every status
  packet; a shutdown error (Shutdown, 63: overheating, electrical shock, overload by
  default) turns the torque off and refuses torque on (result fail) until a reboot;
* the bus watchdog (98): armed (1..127 × 20 ms) with the torque on, it expires when no
  instruction packet came for that long: the servo holds where it is, 98 reads −1, goal
  writes fail (access error) until 98 is written 0 (this emulator accepts only 0 to clear
  it: a strict reading of the manual);
* physics: position = goal, or a first-order lag (``lag_s``) towards it; velocity from the
  motion; current as set by the test.

Faults: :attr:`Servo.silent` (answers nothing), :attr:`Servo.garble` (the next n status
packets with a wrong CRC), :meth:`Servo.raise_error` (hardware error bits), a wrong model
number (``models``). Every decoded instruction is logged (:attr:`Bus.log`).

What it cannot show: the timing of a real bus (no return delay, no USB latency timer), a
servo's control loop, electrical faults of the wiring.
"""

from __future__ import annotations

import math
import os
import select
import threading
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass, field
from types import TracebackType

HEADER = bytes([0xFF, 0xFF, 0xFD, 0x00])
PING, READ, WRITE, REBOOT, STATUS = 0x01, 0x02, 0x03, 0x08, 0x55
SYNC_READ, SYNC_WRITE, FAST_SYNC_READ = 0x82, 0x83, 0x8A
BROADCAST = 0xFE
SYNC_ID = 0xFD
ERR_RESULT, ERR_INSTRUCTION, ERR_CRC, ERR_RANGE, ERR_LENGTH, ERR_LIMIT, ERR_ACCESS = range(1, 8)
ALERT = 0x80
GARBLE_ALWAYS = 1 << 30
POLL_S = 0.005

# The XM430/XM540 control table (e-manual), address: (size, default)
MODEL_NUMBER, FIRMWARE, ID, BAUD, OPERATING_MODE = 0, 6, 7, 8, 11
MAX_POSITION, MIN_POSITION, SHUTDOWN, TORQUE, HW_ERROR = 48, 52, 63, 64, 70
WATCHDOG, GOAL_POSITION, MOVING = 98, 116, 122
PRESENT_CURRENT, PRESENT_VELOCITY, PRESENT_POSITION = 126, 128, 132
TABLE_SIZE = 147
READ_ONLY = {*range(0, 7), 69, 70, *range(120, TABLE_SIZE)}
GOAL_REGISTERS = {*range(100, 108), *range(116, 120)}  # goal PWM, current, velocity, position
DEFAULTS = {
    FIRMWARE: (1, 46),
    BAUD: (1, 3),
    9: (1, 250),
    OPERATING_MODE: (1, 3),
    31: (1, 80),
    38: (2, 1193),
    44: (4, 200),
    MAX_POSITION: (4, 4095),
    MIN_POSITION: (4, 0),
    SHUTDOWN: (1, 0x34),
    68: (1, 2),
    84: (2, 800),
    144: (2, 120),
    146: (1, 30),
}
MODES = {0, 1, 3, 4, 5, 16}
SHUTDOWN_BITS = 0x34


def _crc_table() -> list[int]:
    """CRC-16 with the polynomial 0x8005, MSB first (the e-manual's ``update_crc`` table)."""
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else crc << 1
        table.append(crc & 0xFFFF)
    return table


CRC_TABLE = _crc_table()


def crc16(data: bytes) -> int:
    """The Protocol 2.0 CRC of ``data`` (header to the last parameter)."""
    crc = 0
    for b in data:
        crc = ((crc << 8) ^ CRC_TABLE[((crc >> 8) ^ b) & 0xFF]) & 0xFFFF
    return crc


def stuff(field_: bytes) -> bytes:
    """Byte stuffing of the instruction and parameter field: FF FF FD → FF FF FD FD."""
    out = bytearray()
    for b in field_:
        out.append(b)
        if out[-3:] == b"\xff\xff\xfd":
            out.append(0xFD)
    return bytes(out)


def unstuff(field_: bytes) -> bytes:
    """Undo :func:`stuff`."""
    return field_.replace(b"\xff\xff\xfd\xfd", b"\xff\xff\xfd")


def packet(sid: int, body: bytes) -> bytes:
    """A whole packet: header, id, length, stuffed body (instruction, parameters), CRC."""
    stuffed = stuff(body)
    head = HEADER + bytes([sid]) + (len(stuffed) + 2).to_bytes(2, "little") + stuffed
    return head + crc16(head).to_bytes(2, "little")


@dataclass
class Instruction:
    """One decoded instruction packet.

    Attributes:
        t: When it arrived, on the bus's clock [s].
        sid: Its id (254: broadcast).
        instruction: The instruction byte.
        params: Its parameters, unstuffed.
        crc_ok: Whether its CRC matched.
        refused: Per servo id, the error number a write was refused with.
    """

    t: float
    sid: int
    instruction: int
    params: bytes
    crc_ok: bool = True
    refused: dict[int, int] = field(default_factory=dict)


class Servo:
    """One XM servo: its control table, its rules, and the faults a test injects."""

    def __init__(self, sid: int, model_number: int, lag_s: float, t0: float) -> None:
        self.table = bytearray(TABLE_SIZE)
        self.model_number, self.lag_s = model_number, lag_s
        self.silent = False
        self.garble = 0
        self.current_units = 0
        self.persistent_error = 0
        self._reset(sid)
        self.position = 2048.0
        self.last_rx = self.t = t0
        self._sync_present(0.0)

    def place(self, ticks: int) -> None:
        """Stand the servo at ``ticks`` (power-on: goal and present position there)."""
        self.position = float(ticks)
        self._sync_present(0.0)
        self.table[116:120] = int(ticks).to_bytes(4, "little", signed=True)

    def _reset(self, sid: int) -> None:
        self.table[:] = bytes(TABLE_SIZE)
        self.put(MODEL_NUMBER, 2, self.model_number)
        self.put(ID, 1, sid)
        for addr, (size, value) in DEFAULTS.items():
            self.put(addr, size, value)
        self.put(HW_ERROR, 1, self.persistent_error)

    def get(self, addr: int, size: int, signed: bool = False) -> int:
        """A register's value."""
        return int.from_bytes(self.table[addr : addr + size], "little", signed=signed)

    def put(self, addr: int, size: int, value: int) -> None:
        """Set a register (no rules: the servo's own side)."""
        self.table[addr : addr + size] = (value & ((1 << 8 * size) - 1)).to_bytes(size, "little")

    @property
    def sid(self) -> int:
        """The servo's id (address 7)."""
        return self.table[ID]

    @property
    def torque(self) -> bool:
        """Torque enable (64)."""
        return self.table[TORQUE] == 1

    @property
    def watchdog_expired(self) -> bool:
        """Bus watchdog (98) reads −1."""
        return self.table[WATCHDOG] == 0xFF

    def raise_error(self, bits: int, persistent: bool = False) -> None:
        """Set hardware error status bits (70); a shutdown bit turns the torque off.
        ``persistent``: a reboot does not clear them (the cause is still there)."""
        self.table[HW_ERROR] |= bits
        if persistent:
            self.persistent_error |= bits
        if bits & self.table[SHUTDOWN]:
            self.table[TORQUE] = 0

    def error_byte(self, code: int = 0) -> int:
        """The status packet's error byte: the alert bit while a hardware error stands."""
        return code | (ALERT if self.table[HW_ERROR] else 0)

    # -- time -----------------------------------------------------------------------------

    def advance(self, t: float) -> None:
        """Run the servo to time t [s]: the watchdog first, then the motion."""
        units = self.get(WATCHDOG, 1, signed=True)
        if self.torque and units > 0 and t - self.last_rx > units * 0.02:
            self._move(self.last_rx + units * 0.02)
            self.put(WATCHDOG, 1, -1)
            self.position = float(round(self.position))  # it stops where it is
            self.put(GOAL_POSITION, 4, round(self.position))
        self._move(t)

    def _move(self, t: float) -> None:
        dt = t - self.t
        if dt <= 0:
            return
        before = self.position
        if self.torque:
            goal = self.get(GOAL_POSITION, 4, signed=True)
            k = 1.0 if self.lag_s <= 0 else 1.0 - math.exp(-dt / self.lag_s)
            self.position += (goal - self.position) * k
        self.t = t
        self._sync_present((self.position - before) / dt)

    def _sync_present(self, ticks_per_s: float) -> None:
        self.put(PRESENT_POSITION, 4, round(self.position))
        self.put(PRESENT_VELOCITY, 4, round(ticks_per_s * 60.0 / 4096.0 / 0.229))
        self.put(PRESENT_CURRENT, 2, self.current_units if self.torque else 0)
        self.put(MOVING, 1, int(abs(ticks_per_s) > 1.0))

    # -- instructions ---------------------------------------------------------------------

    def read(self, addr: int, size: int) -> tuple[int, bytes]:
        """(error number, data) of a read."""
        if size == 0 or addr + size > TABLE_SIZE:
            return ERR_ACCESS, b""
        return 0, bytes(self.table[addr : addr + size])

    def write(self, addr: int, data: bytes) -> int:
        """Apply a write by the control table's rules; the error number (0: done)."""
        end = addr + len(data)
        span = set(range(addr, end))
        if not data or end > TABLE_SIZE or span & READ_ONLY:
            return ERR_ACCESS
        if addr < 64 and self.torque:
            return ERR_ACCESS  # EEPROM: torque off only
        if span & GOAL_REGISTERS and self.watchdog_expired:
            return ERR_ACCESS
        new = bytearray(self.table)
        new[addr:end] = data
        value = lambda a, n: int.from_bytes(new[a : a + n], "little", signed=True)  # noqa: E731
        if OPERATING_MODE in span and new[OPERATING_MODE] not in MODES:
            return ERR_RANGE
        if WATCHDOG in span:
            wd = value(WATCHDOG, 1)
            if wd < 0 or (wd > 0 and self.watchdog_expired):
                return ERR_RANGE if wd < 0 else ERR_ACCESS
        if span & {*range(GOAL_POSITION, GOAL_POSITION + 4)} and new[OPERATING_MODE] == 3:
            if not value(MIN_POSITION, 4) <= value(GOAL_POSITION, 4) <= value(MAX_POSITION, 4):
                return ERR_LIMIT
        if TORQUE in span:
            if new[TORQUE] not in (0, 1):
                return ERR_RANGE
            if new[TORQUE] == 1 and self.table[HW_ERROR] & self.table[SHUTDOWN]:
                return ERR_RESULT
        self.table[:] = new
        return 0

    def reboot(self) -> None:
        """Back to the power-on state: RAM to its defaults (torque off, watchdog 0, hardware
        errors cleared unless persistent); EEPROM kept."""
        eeprom = bytes(self.table[:64])
        self._reset(self.sid)
        self.table[:64] = eeprom
        self._sync_present(0.0)


class Bus:
    """Servos on one pseudo-terminal (see the module docstring); a context manager.

    Args:
        ids: The servo ids on the bus.
        models: Model number per id (default 1020, an XM430-W350).
        clock: A function giving the time [s] (default: ``time.monotonic``); a
            :class:`~conebot.robot.clock.ManualClock`'s ``now`` runs the watchdog and the
            physics in step with the driver.
        lag_s: Time constant of each servo's first-order lag [s] (0: position = goal).
    """

    def __init__(
        self,
        ids: list[int],
        models: dict[int, int] | None = None,
        *,
        clock: Callable[[], float] | None = None,
        lag_s: float = 0.0,
        positions: dict[int, int] | None = None,
    ) -> None:
        self.clock = clock or time.monotonic
        t0 = self.clock()
        models = models or {}
        self.servos = {sid: Servo(sid, models.get(sid, 1020), lag_s, t0) for sid in ids}
        for sid, ticks in (positions or {}).items():  # where the arm stands at power-on
            self.servos[sid].place(ticks)
        self.log: list[Instruction] = []
        self.lock = threading.RLock()
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        self._buf = bytearray()
        self._stop = threading.Event()
        self._synced = threading.Event()
        self._thread = threading.Thread(target=self._serve, name="dxl-bus", daemon=True)

    def __enter__(self) -> Bus:
        self._thread.start()
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """Stop the thread and close the pty."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    def sync(self, timeout_s: float = 2.0) -> None:
        """Wait until the servos have handled every byte the host has written so far.

        A broadcast write gets no status packet, so the host returns before the bus has read
        it; call this before moving a manual clock on. It writes a marker packet (id 253,
        reserved by the protocol) after the host's bytes, on the host's side of the pty, and
        waits for the thread to reach it (the tty keeps the order).

        Raises:
            TimeoutError: The marker was not reached within ``timeout_s`` [s].
        """
        self._synced.clear()
        os.write(self._slave, packet(SYNC_ID, bytes([PING])))
        if not self._synced.wait(timeout_s):
            raise TimeoutError(f"the bus did not reach the sync marker in {timeout_s} s")

    def tick(self) -> None:
        """Run every servo to the clock's time (the watchdog and the motion)."""
        with self.lock:
            t = self.clock()
            for s in self.servos.values():
                s.advance(t)

    def goal_writes(self) -> list[dict[int, int]]:
        """Goal positions the host sent, per instruction: {id: ticks} (refused ones left out)."""
        out = []
        with self.lock:
            for ins in self.log:
                addr = int.from_bytes(ins.params[0:2], "little") if len(ins.params) >= 2 else -1
                if ins.instruction == SYNC_WRITE and addr == GOAL_POSITION:
                    size = int.from_bytes(ins.params[2:4], "little")
                    rows = ins.params[4:]
                    goals = {}
                    for k in range(0, len(rows), 1 + size):
                        sid = rows[k]
                        if sid not in ins.refused:
                            goals[sid] = int.from_bytes(
                                rows[k + 1 : k + 1 + size], "little", signed=True
                            )
                    out.append(goals)
        return out

    def count(self, instruction: int) -> int:
        """How many packets of this instruction arrived."""
        with self.lock:
            return sum(1 for i in self.log if i.instruction == instruction)

    # -- the wire -------------------------------------------------------------------------

    def _serve(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self._master], [], [], POLL_S)
            if not ready:
                self.tick()
                continue
            with self.lock:
                try:
                    chunk = os.read(self._master, 4096)
                except OSError:
                    return
                self._buf += chunk
                for sid, raw, ok in self._packets():
                    for reply in self._handle(sid, raw, ok):
                        os.write(self._master, reply)

    def _packets(self) -> list[tuple[int, bytes, bool]]:
        """Whole packets in the buffer: (id, unstuffed body, CRC ok)."""
        out = []
        while True:
            start = self._buf.find(HEADER)
            if start < 0:
                del self._buf[:-3]
                return out
            del self._buf[:start]
            if len(self._buf) < 7:
                return out
            total = 7 + int.from_bytes(self._buf[5:7], "little")
            if len(self._buf) < total:
                return out
            raw = bytes(self._buf[:total])
            del self._buf[:total]
            ok = crc16(raw[:-2]) == int.from_bytes(raw[-2:], "little")
            out.append((raw[4], unstuff(raw[7:-2]), ok))

    def _status(self, s: Servo, code: int, params: bytes = b"") -> list[bytes]:
        if s.silent:
            return []
        reply = packet(s.sid, bytes([STATUS, s.error_byte(code)]) + params)
        if s.garble:
            s.garble -= 1
            reply = reply[:-2] + bytes([reply[-2] ^ 0xFF, reply[-1]])
        return [reply]

    def _handle(self, sid: int, body: bytes, ok: bool) -> list[bytes]:
        if sid == SYNC_ID:  # the test's marker, not the host's: no log, no watchdog
            self._synced.set()
            return []
        t = self.clock()
        ins = Instruction(t, sid, body[0] if body else -1, body[1:], ok)
        self.log.append(ins)
        live = [s for s in self.servos.values() if not s.silent]
        for s in live:
            s.advance(t)
        if not ok:
            target = self.servos.get(sid)
            return self._status(target, ERR_CRC) if target and not target.silent else []
        for s in live:  # every valid instruction packet on the bus feeds the watchdog
            s.last_rx = t
        p, op = ins.params, ins.instruction
        if op == SYNC_WRITE:
            addr, size = int.from_bytes(p[0:2], "little"), int.from_bytes(p[2:4], "little")
            for k in range(4, len(p), 1 + size):
                s = self.servos.get(p[k])
                if s is not None and not s.silent:
                    err = s.write(addr, p[k + 1 : k + 1 + size])
                    if err:
                        ins.refused[s.sid] = err
            return []
        if op == SYNC_READ:
            addr, size = int.from_bytes(p[0:2], "little"), int.from_bytes(p[2:4], "little")
            out = []
            for k in p[4:]:
                if k in self.servos:
                    err, data = self.servos[k].read(addr, size)
                    out += self._status(self.servos[k], err, data)
            return out
        s = self.servos.get(sid)
        if s is None or s.silent:
            return []
        if op == PING:
            return self._status(
                s, 0, s.model_number.to_bytes(2, "little") + bytes([s.table[FIRMWARE]])
            )
        if op == READ and len(p) == 4:
            err, data = s.read(int.from_bytes(p[0:2], "little"), int.from_bytes(p[2:4], "little"))
            return self._status(s, err, data)
        if op == WRITE and len(p) >= 3:
            err = s.write(int.from_bytes(p[0:2], "little"), p[2:])
            if err:
                ins.refused[s.sid] = err
            return self._status(s, err)
        if op == REBOOT:
            reply = self._status(s, 0)
            s.reboot()
            return reply
        return self._status(s, ERR_LENGTH if op in (READ, WRITE) else ERR_INSTRUCTION)
