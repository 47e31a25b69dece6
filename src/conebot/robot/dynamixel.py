"""The Dynamixel driver: XM430/XM540 servos on a Protocol 2.0 bus, through ``dynamixel-sdk``.

Wiring assumed: one half-duplex TTL or RS-485 bus (a U2D2 or similar USB adapter) with the
four servos of the cell's ``[driver]`` table, ids and models as listed there, all at
``baud``. The SDK is an optional extra (``pip install 'conebot[robot]'``), imported when a
driver is made.

* :meth:`~DynamixelDriver.connect` opens the port, pings every servo (bounded retries),
  checks each model number against the cell, writes operating mode 3 (position) and the
  position limits (the cell's joint limits in ticks) where they differ — EEPROM, so only with
  the torque off — and arms the bus watchdog (``watchdog_s`` in 20 ms units).
* Each cycle is one Sync Read of present current, velocity and position (addresses 126..135)
  and one Sync Write of goal position (116). A servo whose status packet carries the alert
  bit is asked for its torque and hardware error status (64..70): the faults come from those
  bits. A servo whose status is lost (timeout, bad CRC) is read once more on its own; still
  lost, it is reported as ``lost feedback`` at its last known angle.
* The servos' bus watchdog counts every instruction packet: if the host falls silent for
  ``watchdog_s`` with the torque on, each servo stops where it is and refuses goal writes
  until :meth:`~DynamixelDriver.hold` clears it. The driver notices such a gap on its own
  clock and reads the watchdog register back, reporting ``watchdog`` faults.
* :meth:`~DynamixelDriver.close` leaves the servos as they are (torque on: the watchdog
  stops them) and closes the port.

The calibration and the control table are in :mod:`conebot.robot.dxl_table`. Timeouts are
the SDK's own: a status packet is awaited for its transmission time plus 34 ms (twice the
USB adapter's 16 ms latency timer, plus 2 ms).
"""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.cell import Cell
from conebot.robot import dxl_table as dxl
from conebot.robot.clock import Clock, WallClock
from conebot.robot.driver import DOF, BaseDriver, DriverError, JointFault, JointState
from conebot.robot.ideal import cell_limits

RETRIES = 3
"""Tries of one transaction (a ping, a write, a read) before the driver gives up."""
LOST_RETRIES = 1
"""Extra tries of one servo's feedback when its Sync Read status was lost (a cycle stays short:
the loop tolerates ``lost_frames_max`` lost frames)."""
REBOOT_PINGS = 30
"""Pings awaiting a rebooted servo (about 35 ms each when it does not answer yet)."""
WATCHDOG_SUSPECT = 0.5
"""A gap between transactions of this fraction of ``watchdog_s`` makes the driver read the
servos' watchdog back (an expired watchdog is not an alert: only the register shows it)."""
COMM_WORDS = {-1000: "the port is busy", -1001: "the instruction could not be sent",
              -1002: "no status packet", -2000: "an invalid instruction packet",
              -3001: "no status packet (timeout)",
              -3002: "a garbled status packet (bad CRC or length)"}  # fmt: skip
"""The SDK's communication results, in words."""


def _sdk() -> Any:
    """The ``dynamixel_sdk`` module, or a :class:`DriverError` saying how to install it."""
    try:
        import dynamixel_sdk
    except ImportError:
        raise DriverError("the dynamixel driver needs the dynamixel-sdk package: "
                          "pip install 'conebot[robot]'") from None  # fmt: skip
    return dynamixel_sdk


def _check_port_path(port: str) -> None:
    """Refuse a port path that is absent or is not a character device (POSIX only)."""
    if os.name != "posix":
        return
    try:
        mode = os.stat(port).st_mode
    except FileNotFoundError:
        raise DriverError(f"serial port {port!r} does not exist (is the USB adapter plugged "
                          "in?)") from None  # fmt: skip
    except OSError as exc:
        raise DriverError(f"serial port {port!r} cannot be examined: {exc.strerror}") from None
    if not stat.S_ISCHR(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "a regular file or other non-device"
        raise DriverError(f"serial port {port!r} is not a serial device: it is {kind}")


class DynamixelDriver(BaseDriver):
    """Four Dynamixel X-series servos on one Protocol 2.0 bus (see the module docstring).

    Args:
        cell: The cell: limits, rate, watchdog and the servos of ``cell.driver``.
        port: The serial port's path ("/dev/ttyUSB0", "COM3").
        baud: Bus speed [bit/s]; default ``cell.driver.baud``.
        clock: The clock stamping each state (default: a :class:`~conebot.robot.clock.WallClock`).
        retries: Tries of each transaction before giving up, 1..10.

    Raises:
        DriverError: The cell names no servos, or its joint limits do not fit one servo turn.
        InputError: ``retries`` out of range.

    Example:
        >>> from conebot.config import load_cell
        >>> DynamixelDriver(load_cell("compact"), "/dev/ttyUSB0").positions_max.tolist()
        [4040, 4040, 4040, 4040]
    """

    name = "dynamixel"

    def __init__(self, cell: Cell, port: str, *, baud: int | None = None,
                 clock: Clock | None = None, retries: int = RETRIES) -> None:  # fmt: skip
        p = cell.driver
        super().__init__(cell_limits(cell), p.rate_hz, p.watchdog_s)
        where = f"{cell.source}: driver"
        if len(p.ids) != DOF or len(p.models) != DOF:
            raise DriverError(f"{where}: the dynamixel driver needs 4 servo ids and models; the "
                              f"cell names ids = {list(p.ids)}, models = {list(p.models)}")
        if isinstance(retries, bool) or not isinstance(retries, int) or not 1 <= retries <= 10:
            raise InputError.invalid("retries", retries, "an integer 1..10", "dynamixel driver")
        self.cell, self.params, self.port_name = cell, p, str(port)
        self.baud = int(p.baud if baud is None else baud)
        self.clock: Clock = clock if clock is not None else WallClock()
        self.retries = retries
        ends = dxl.ticks_from_q(np.array([self.limits.position_min, self.limits.position_max]), p)
        lo, hi = np.floor(ends.min(axis=0)), np.ceil(ends.max(axis=0))
        for j in range(DOF):
            if lo[j] < 0 or hi[j] > dxl.MAX_TICK:
                deg = np.degrees([self.limits.position_min[j], self.limits.position_max[j]])
                raise DriverError(
                    f"{where}: joint {j + 1}'s limits {deg[0]:.6g}..{deg[1]:.6g}° map to ticks "
                    f"{lo[j]:.0f}..{hi[j]:.0f} with its zero_offset_deg, direction and "
                    f"gear_ratio; position mode allows 0..{dxl.MAX_TICK} (one motor turn)")
        # the position limits written to each servo (4,) [ticks]
        self.positions_min, self.positions_max = lo.astype(int), hi.astype(int)
        self._sdk: Any = None
        self._port: Any = None
        self._ph: Any = None
        self._write: Any = None
        self._q = np.zeros(DOF)
        self._last_tx = -math.inf
        self._watchdog_units = max(1, min(127, round(p.watchdog_s / dxl.WATCHDOG_UNIT_S)))

    # -- transactions ---------------------------------------------------------------------

    def _servo(self, j: int) -> str:
        return f"joint {j + 1} (id {self.params.ids[j]})"

    def _call(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        """One SDK call; an OS error (the port vanished) becomes a DriverError."""
        try:
            return fn(*args)
        except OSError as exc:  # pyserial's SerialException is an OSError
            raise DriverError(f"{self.port_name}: {what} failed: {exc}") from None

    def _txrx(self, j: int, what: str, fn: Callable[..., Any], *args: Any,
              tries: int | None = None) -> tuple[Any, int]:  # fmt: skip
        """Run an SDK call returning ``(..., result, error)`` on servo j until it answers.

        Returns:
            The first value (None for writes) and the status packet's error byte.
        """
        result = 0
        for _ in range(tries or self.retries):
            out = self._call(what, fn, self._port, self.params.ids[j], *args)
            result, error = out[-2], out[-1]
            if result == self._sdk.COMM_SUCCESS:
                return (out[0] if len(out) == 3 else None), int(error)
        raise DriverError(f"{self.port_name}: no answer from {self._servo(j)} to {what} after "
                          f"{tries or self.retries} tries: {COMM_WORDS.get(result, result)}")

    def _check_status(self, j: int, what: str, error: int) -> None:
        code = error & ~dxl.ALERT
        if code:
            raise DriverError(f"{self.port_name}: {self._servo(j)} refused {what}: "
                              f"{dxl.PROTOCOL_ERRORS.get(code, code)}"
                              + (" (the servo reports a hardware error)"
                                 if error & dxl.ALERT else ""))  # fmt: skip

    def _read_reg(self, j: int, name: str) -> int:
        addr, size = dxl.REGISTERS[name]
        fn = {1: self._ph.read1ByteTxRx, 2: self._ph.read2ByteTxRx, 4: self._ph.read4ByteTxRx}
        value, error = self._txrx(j, f"a read of {name} ({addr})", fn[size], addr)
        self._check_status(j, f"a read of {name} ({addr})", error)
        return int(value)

    def _write_reg(self, j: int, name: str, value: int) -> None:
        addr, size = dxl.REGISTERS[name]
        fn = {1: self._ph.write1ByteTxRx, 4: self._ph.write4ByteTxRx}[size]
        what = f"{name} ({addr}) = {value}"
        _, error = self._txrx(j, what, fn, addr, value & (1 << 8 * size) - 1)
        self._check_status(j, what, error)

    def _block(self, j: int, addr: int, size: int) -> bytes:
        data, error = self._txrx(j, f"a read of {size} bytes at {addr}", self._ph.readTxRx,
                                 addr, size)  # fmt: skip
        self._check_status(j, f"a read at {addr}", error & ~dxl.ALERT)
        return bytes(data)

    def _sync_read(self) -> tuple[list[bytes | None], list[int], list[str]]:
        """One Sync Read of the feedback block: per joint its bytes (None: lost), the status
        error byte, and why it was lost."""
        addr, size = dxl.FEEDBACK
        ids = list(self.params.ids)
        # The SDK's GroupSyncRead drops each status packet's error byte (the alert bit): its
        # two halves, syncReadTx and readRx, keep it.
        sent = self._call("a sync read", self._ph.syncReadTx, self._port, addr, size, ids,
                          len(ids), False)  # fmt: skip
        data: list[bytes | None] = [None] * DOF
        errors, why = [0] * DOF, ["no status packet"] * DOF
        for j, sid in enumerate(ids):
            if sent != self._sdk.COMM_SUCCESS:
                why[j] = COMM_WORDS.get(sent, str(sent))
                continue
            raw, result, error = self._call("a sync read", self._ph.readRx, self._port, sid, size)
            if result == self._sdk.COMM_SUCCESS and not error & ~dxl.ALERT:
                data[j], errors[j] = bytes(raw), int(error)
            else:
                why[j] = (COMM_WORDS.get(result, str(result)) if result != self._sdk.COMM_SUCCESS
                          else dxl.PROTOCOL_ERRORS.get(error & ~dxl.ALERT, str(error)))  # fmt: skip
        for j in range(DOF):  # a lost status, once more on its own
            if data[j] is None:
                try:
                    raw, error = self._txrx(j, "a feedback read", self._ph.readTxRx, addr, size,
                                            tries=LOST_RETRIES)  # fmt: skip
                except DriverError:
                    continue
                if not error & ~dxl.ALERT:
                    data[j], errors[j] = bytes(raw), error
        return data, errors, why

    def _sync_write_goal(self, ticks: Sequence[int]) -> None:
        self._write.clearParam()
        for sid, tk in zip(self.params.ids, ticks, strict=True):
            self._write.addParam(sid, list(int(tk).to_bytes(4, "little", signed=True)))
        result = self._call("a sync write of goal positions", self._write.txPacket)
        if result != self._sdk.COMM_SUCCESS:
            raise DriverError(f"{self.port_name}: the sync write of goal positions failed: "
                              f"{COMM_WORDS.get(result, result)}")  # fmt: skip

    # -- life cycle -----------------------------------------------------------------------

    def _connect(self) -> None:
        self._sdk = sdk = _sdk()
        port = sdk.PortHandler(self.port_name)
        if port.getCFlagBaud(self.baud) <= 0:
            raise DriverError(f"baud = {self.baud} is not a speed the dynamixel-sdk can set; "
                              "allowed: 57600, 115200, 1000000, 2000000, 3000000, 4000000")
        _check_port_path(self.port_name)
        try:
            port.setBaudRate(self.baud)  # opens the port
        except OSError as exc:
            hint = " (is the user in the dialout group?)" if exc.errno == 13 else ""
            raise DriverError(f"serial port {self.port_name!r} cannot be opened: {exc}{hint}"
                              ) from None  # fmt: skip
        self._port, self._ph = port, sdk.PacketHandler(2.0)
        self._write = sdk.GroupSyncWrite(port, self._ph, *dxl.REGISTERS["goal_position"])
        try:
            self._identify()
            torque = [self._configure(j) for j in range(DOF)]
            self.torque_on = all(torque)
            self._arm_watchdog()
            self._q = self._read().q
        except BaseException:
            try:
                port.closePort()
            except OSError:
                pass  # the error that stopped the connect is the one to report
            raise

    def _identify(self) -> None:
        for j, want in enumerate(self.params.models):
            try:
                number, _ = self._txrx(j, "a ping", self._ph.ping)
            except DriverError as exc:
                if j == 0:
                    raise DriverError(f"{exc}; is {self.port_name} a Dynamixel bus at "
                                      f"{self.baud} bit/s, with the servos powered?") from None
                raise DriverError(f"{exc} (joints 1..{j} answered)") from None
            expected = dxl.MODELS[want].number
            if number != expected:
                raise DriverError(
                    f"{self.port_name}: {self._servo(j)} is model number {number} "
                    f"({dxl.model_name(number)}); the cell ({self.cell.source}: driver.models) "
                    f"says {want} (model number {expected})")

    def _configure(self, j: int) -> bool:
        """Position mode and the position limits on servo j (written only where they differ);
        returns whether its torque is on."""
        torque = self._read_reg(j, "torque_enable") == 1
        want = {"operating_mode": dxl.POSITION_MODE,
                "max_position_limit": int(self.positions_max[j]),
                "min_position_limit": int(self.positions_min[j])}  # fmt: skip
        differ = {k: v for k, v in want.items() if self._read_reg(j, k) != v}
        if differ and torque:
            raise DriverError(
                f"{self.port_name}: {self._servo(j)} has its torque on and its "
                f"{', '.join(differ)} differ from the cell's ({differ}); these are EEPROM, "
                "writable only with the torque off: turn it off (release) and connect again")
        for k, v in differ.items():
            self._write_reg(j, k, v)
        return torque

    def _arm_watchdog(self) -> None:
        """Clear an expired watchdog (0) and arm it again (watchdog_s in 20 ms units)."""
        for j in range(DOF):
            self._write_reg(j, "bus_watchdog", 0)
            self._write_reg(j, "bus_watchdog", self._watchdog_units)
        self._last_tx = self.clock.now()

    def _close(self) -> None:
        self._call("closing the port", self._port.closePort)

    def _watchdog_faults(self, t: float) -> list[JointFault]:
        if not self.torque_on or t - self._last_tx < WATCHDOG_SUSPECT * self.watchdog_s:
            return []
        out = []
        for j in range(DOF):
            if self._read_reg(j, "bus_watchdog") == 0xFF:  # −1: it expired
                out.append(JointFault(j + 1, "watchdog", f"id {self.params.ids[j]}: no "
                                      f"instruction for {t - self._last_tx:.3f} s ≥ "
                                      f"{self._watchdog_units * dxl.WATCHDOG_UNIT_S:g} s; the "
                                      "servo holds until hold()"))  # fmt: skip
        return out

    def _read(self) -> JointState:
        t = self.clock.now()
        faults = self._watchdog_faults(t)
        data, errors, why = self._sync_read()
        self._last_tx = t
        raw = np.zeros((3, DOF))
        torque_on = self.torque_on
        for j, block in enumerate(data):
            if block is None:
                raw[2, j] = np.nan
                faults.append(JointFault(j + 1, "lost feedback",
                                         f"id {self.params.ids[j]}: {why[j]}"))  # fmt: skip
                continue
            raw[:, j] = (int.from_bytes(block[0:2], "little", signed=True),
                         int.from_bytes(block[2:6], "little", signed=True),
                         int.from_bytes(block[6:10], "little", signed=True))  # fmt: skip
            if errors[j] & dxl.ALERT:
                status = self._block(j, *dxl.STATUS_BLOCK)
                torque_on = torque_on and status[0] == 1
                faults += dxl.faults_from_hardware_error(j + 1, status[6], self.params.ids[j])
        q = dxl.q_from_ticks(raw[2], self.params)
        lost = np.isnan(q)
        q[lost] = self._q[lost]
        self._q = q
        qd = np.where(lost, 0.0, dxl.qd_from_velocity(raw[1], self.params))
        effort = np.where(lost, 0.0, dxl.effort_from_current(raw[0], self.params))
        return JointState(t, q.copy(), qd, effort, tuple(faults), torque_on)

    def _command(self, q: FloatArray, qd_ff: FloatArray) -> None:
        # qd_ff is not sent: position mode with no profile follows the streamed set points.
        t = self.clock.now()
        self._sync_write_goal([round(x) for x in dxl.ticks_from_q(q, self.params)])
        self._last_tx = t

    def _hold(self) -> None:
        data, _, why = self._sync_read()
        lost = [f"{self._servo(j)}: {why[j]}" for j, b in enumerate(data) if b is None]
        if lost:
            raise DriverError(f"{self.port_name}: cannot hold without the present positions: "
                              + "; ".join(lost))  # fmt: skip
        for j in range(DOF):  # a watchdog that expired makes goal writes read-only
            self._write_reg(j, "bus_watchdog", 0)
        self._sync_write_goal([int.from_bytes(b[6:10], "little", signed=True)
                               for b in data if b is not None])  # fmt: skip
        for j in range(DOF):
            self._write_reg(j, "torque_enable", 1)
        self._arm_watchdog()

    def _release(self) -> None:
        for j in range(DOF):
            self._write_reg(j, "torque_enable", 0)

    def reboot(self, joint: int | None = None) -> None:
        """Reboot one servo (joint 1..4) or all (None): clears their hardware errors. A rebooted
        servo comes back with its torque off; the driver counts the torque as off until
        :meth:`hold`, and arms the watchdog again.

        Raises:
            DriverError: A servo did not answer the reboot or did not come back in time.
            InputError: ``joint`` not 1..4.
        """
        self._need()
        if joint is not None and joint not in range(1, DOF + 1):
            raise InputError.invalid("joint", joint, "1..4 or None (all)", "reboot")
        for j in range(DOF) if joint is None else (joint - 1,):
            self._check_status(j, "a reboot", self._txrx(j, "a reboot", self._ph.reboot)[1])
            self._txrx(j, "a ping after the reboot", self._ph.ping, tries=REBOOT_PINGS)
        self.torque_on = False
        self._arm_watchdog()
