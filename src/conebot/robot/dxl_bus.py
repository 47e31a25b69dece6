"""One Dynamixel Protocol 2.0 bus through ``dynamixel-sdk``: the port, and its transactions
with bounded retries, each failure a :class:`~conebot.robot.driver.DriverError` in words.

A register read or write, a block read, one Sync Read of the feedback block of every servo
(with a lost status read once more on its own) and one Sync Write of goal positions; what
they mean for the arm is :class:`~conebot.robot.dynamixel.DynamixelDriver`'s. The SDK is an
optional extra (``pip install 'conebot[robot]'``), imported when the bus is opened.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Sequence
from typing import Any

from conebot.robot import dxl_table as dxl
from conebot.robot.driver import DOF, DriverError

RETRIES = 3
"""Tries of one transaction (a ping, a write, a read) before the driver gives up."""
LOST_RETRIES = 1
"""Extra tries of one servo's feedback when its Sync Read status was lost (a cycle stays short:
the loop tolerates ``lost_frames_max`` lost frames)."""
COMM_WORDS = {
    -1000: "the port is busy",
    -1001: "the instruction could not be sent",
    -1002: "no status packet",
    -2000: "an invalid instruction packet",
    -3001: "no status packet (timeout)",
    -3002: "a garbled status packet (bad CRC or length)",
}
"""The SDK's communication results, in words."""


def _sdk() -> Any:
    """The ``dynamixel_sdk`` module, or a :class:`DriverError` saying how to install it."""
    try:
        import dynamixel_sdk
    except ImportError:
        raise DriverError(
            "the dynamixel driver needs the dynamixel-sdk package: pip install 'conebot[robot]'"
        ) from None
    return dynamixel_sdk


def _check_port_path(port: str) -> None:
    """Refuse a port path that is absent or is not a character device (POSIX only)."""
    if os.name != "posix":
        return
    try:
        mode = os.stat(port).st_mode
    except FileNotFoundError:
        raise DriverError(
            f"serial port {port!r} does not exist (is the USB adapter plugged in?)"
        ) from None
    except OSError as exc:
        raise DriverError(f"serial port {port!r} cannot be examined: {exc.strerror}") from None
    if not stat.S_ISCHR(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "a regular file or other non-device"
        raise DriverError(f"serial port {port!r} is not a serial device: it is {kind}")


class DxlBus:
    """The four servos' bus (see the module docstring); :meth:`open` opens it.

    Args:
        port_name: The serial port's path ("/dev/ttyUSB0", "COM3").
        baud: Bus speed [bit/s].
        ids: The servos' ids, joint 1 first.
        retries: Tries of each transaction before giving up.
    """

    def __init__(self, port_name: str, baud: int, ids: Sequence[int], retries: int) -> None:
        self.port_name, self.baud, self.ids, self.retries = port_name, baud, tuple(ids), retries
        self.sdk: Any = None
        self.port: Any = None
        self.ph: Any = None
        """The SDK's packet handler (pings and reboots go through it)."""
        self._write: Any = None

    def open(self) -> None:
        """Load the SDK, check the baud and the port's path, open the port.

        Raises:
            DriverError: No SDK, a baud it cannot set, or a port that cannot be opened.
        """
        self.sdk = sdk = _sdk()
        port = sdk.PortHandler(self.port_name)
        if port.getCFlagBaud(self.baud) <= 0:
            raise DriverError(
                f"baud = {self.baud} is not a speed the dynamixel-sdk can set; "
                "allowed: 57600, 115200, 1000000, 2000000, 3000000, 4000000"
            )
        _check_port_path(self.port_name)
        try:
            port.setBaudRate(self.baud)  # opens the port
        except OSError as exc:
            hint = " (is the user in the dialout group?)" if exc.errno == 13 else ""
            raise DriverError(
                f"serial port {self.port_name!r} cannot be opened: {exc}{hint}"
            ) from None
        self.port, self.ph = port, sdk.PacketHandler(2.0)
        self._write = sdk.GroupSyncWrite(port, self.ph, *dxl.REGISTERS["goal_position"])

    def servo(self, j: int) -> str:
        """Servo j (0..3) in words: ``joint 1 (id 11)``."""
        return f"joint {j + 1} (id {self.ids[j]})"

    def call(self, what: str, fn: Callable[..., Any], *args: Any) -> Any:
        """One SDK call; an OS error (the port vanished) becomes a DriverError."""
        try:
            return fn(*args)
        except OSError as exc:  # pyserial's SerialException is an OSError
            raise DriverError(f"{self.port_name}: {what} failed: {exc}") from None

    def txrx(
        self, j: int, what: str, fn: Callable[..., Any], *args: Any, tries: int | None = None
    ) -> tuple[Any, int]:
        """Run an SDK call returning ``(..., result, error)`` on servo j until it answers.

        Returns:
            The first value (None for writes) and the status packet's error byte.
        """
        result = 0
        for _ in range(tries or self.retries):
            out = self.call(what, fn, self.port, self.ids[j], *args)
            result, error = out[-2], out[-1]
            if result == self.sdk.COMM_SUCCESS:
                return (out[0] if len(out) == 3 else None), int(error)
        raise DriverError(
            f"{self.port_name}: no answer from {self.servo(j)} to {what} after "
            f"{tries or self.retries} tries: {COMM_WORDS.get(result, result)}"
        )

    def check_status(self, j: int, what: str, error: int) -> None:
        """Refuse a status packet's error byte (the alert bit aside) from servo j."""
        code = error & ~dxl.ALERT
        if code:
            raise DriverError(
                f"{self.port_name}: {self.servo(j)} refused {what}: "
                f"{dxl.PROTOCOL_ERRORS.get(code, code)}"
                + (" (the servo reports a hardware error)" if error & dxl.ALERT else "")
            )

    def read_reg(self, j: int, name: str) -> int:
        """The register ``name`` (:data:`~conebot.robot.dxl_table.REGISTERS`) of servo j."""
        addr, size = dxl.REGISTERS[name]
        fn = {1: self.ph.read1ByteTxRx, 2: self.ph.read2ByteTxRx, 4: self.ph.read4ByteTxRx}
        value, error = self.txrx(j, f"a read of {name} ({addr})", fn[size], addr)
        self.check_status(j, f"a read of {name} ({addr})", error)
        return int(value)

    def write_reg(self, j: int, name: str, value: int) -> None:
        """Write ``value`` to the register ``name`` of servo j."""
        addr, size = dxl.REGISTERS[name]
        fn = {1: self.ph.write1ByteTxRx, 4: self.ph.write4ByteTxRx}[size]
        what = f"{name} ({addr}) = {value}"
        _, error = self.txrx(j, what, fn, addr, value & (1 << 8 * size) - 1)
        self.check_status(j, what, error)

    def block(self, j: int, addr: int, size: int) -> bytes:
        """``size`` bytes of servo j's control table from ``addr``."""
        data, error = self.txrx(
            j, f"a read of {size} bytes at {addr}", self.ph.readTxRx, addr, size
        )
        self.check_status(j, f"a read at {addr}", error & ~dxl.ALERT)
        return bytes(data)

    def sync_read(self) -> tuple[list[bytes | None], list[int], list[str]]:
        """One Sync Read of the feedback block: per joint its bytes (None: lost), the status
        error byte, and why it was lost."""
        addr, size = dxl.FEEDBACK
        ids = list(self.ids)
        # The SDK's GroupSyncRead drops each status packet's error byte (the alert bit): its
        # two halves, syncReadTx and readRx, keep it.
        sent = self.call(
            "a sync read", self.ph.syncReadTx, self.port, addr, size, ids, len(ids), False
        )
        data: list[bytes | None] = [None] * DOF
        errors, why = [0] * DOF, ["no status packet"] * DOF
        for j, sid in enumerate(ids):
            if sent != self.sdk.COMM_SUCCESS:
                why[j] = COMM_WORDS.get(sent, str(sent))
                continue
            raw, result, error = self.call("a sync read", self.ph.readRx, self.port, sid, size)
            if result == self.sdk.COMM_SUCCESS and not error & ~dxl.ALERT:
                data[j], errors[j] = bytes(raw), int(error)
            else:
                why[j] = (
                    COMM_WORDS.get(result, str(result))
                    if result != self.sdk.COMM_SUCCESS
                    else dxl.PROTOCOL_ERRORS.get(error & ~dxl.ALERT, str(error))
                )
        for j in range(DOF):  # a lost status, once more on its own
            if data[j] is None:
                try:
                    raw, error = self.txrx(
                        j, "a feedback read", self.ph.readTxRx, addr, size, tries=LOST_RETRIES
                    )
                except DriverError:
                    continue
                if not error & ~dxl.ALERT:
                    data[j], errors[j] = bytes(raw), error
        return data, errors, why

    def sync_write_goal(self, ticks: Sequence[int]) -> None:
        """One Sync Write of the four goal positions [ticks]."""
        self._write.clearParam()
        for sid, tk in zip(self.ids, ticks, strict=True):
            self._write.addParam(sid, list(int(tk).to_bytes(4, "little", signed=True)))
        result = self.call("a sync write of goal positions", self._write.txPacket)
        if result != self.sdk.COMM_SUCCESS:
            raise DriverError(
                f"{self.port_name}: the sync write of goal positions failed: "
                f"{COMM_WORDS.get(result, result)}"
            )

    def close(self) -> None:
        """Close the port."""
        self.call("closing the port", self.port.closePort)
