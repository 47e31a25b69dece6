"""The Dynamixel driver: XM430/XM540 servos on a Protocol 2.0 bus, through ``dynamixel-sdk``.

One half-duplex TTL or RS-485 bus with the four servos of the cell's ``[driver]`` table. The
SDK is an optional extra (``pip install 'conebot[robot]'``), imported when a driver is made.
:meth:`~DynamixelDriver.connect` checks every servo and writes position mode and limits where
they differ (EEPROM: torque off only); each cycle is one Sync Read of present current,
velocity and position and one Sync Write of goal position; the servos' bus watchdog stops
them when the host falls silent for ``watchdog_s``, and :meth:`~DynamixelDriver.hold` clears
it. The calibration and control table are in :mod:`conebot.robot.dxl_table`, the bus's
transactions in :mod:`conebot.robot.dxl_bus`.

Wiring, addresses, faults, retries, timeouts: ``docs/robot.md``, "The Dynamixel backend".
"""

from __future__ import annotations

import math

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.cell import Cell
from conebot.robot import dxl_table as dxl
from conebot.robot.clock import Clock, WallClock
from conebot.robot.driver import DOF, BaseDriver, DriverError, JointFault, JointState
from conebot.robot.dxl_bus import RETRIES, DxlBus
from conebot.robot.ideal import cell_limits

REBOOT_PINGS = 30
"""Pings awaiting a rebooted servo (about 35 ms each when it does not answer yet)."""
WATCHDOG_SUSPECT = 0.5
"""A gap between transactions of this fraction of ``watchdog_s`` makes the driver read the
servos' watchdog back (an expired watchdog is not an alert: only the register shows it)."""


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

    def __init__(
        self,
        cell: Cell,
        port: str,
        *,
        baud: int | None = None,
        clock: Clock | None = None,
        retries: int = RETRIES,
    ) -> None:
        p = cell.driver
        super().__init__(cell_limits(cell), p.rate_hz, p.watchdog_s)
        where = f"{cell.source}: driver"
        if len(p.ids) != DOF or len(p.models) != DOF:
            raise DriverError(
                f"{where}: the dynamixel driver needs 4 servo ids and models; the "
                f"cell names ids = {list(p.ids)}, models = {list(p.models)}"
            )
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
                    f"gear_ratio; position mode allows 0..{dxl.MAX_TICK} (one motor turn)"
                )
        # the position limits written to each servo (4,) [ticks]
        self.positions_min, self.positions_max = lo.astype(int), hi.astype(int)
        self._bus = DxlBus(self.port_name, self.baud, p.ids, retries)
        self._q = np.zeros(DOF)
        self._last_tx = -math.inf
        self._watchdog_units = max(1, min(127, round(p.watchdog_s / dxl.WATCHDOG_UNIT_S)))

    # -- life cycle -----------------------------------------------------------------------

    def _connect(self) -> None:
        self._bus.open()
        port = self._bus.port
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
                number, _ = self._bus.txrx(j, "a ping", self._bus.ph.ping)
            except DriverError as exc:
                if j == 0:
                    raise DriverError(
                        f"{exc}; is {self.port_name} a Dynamixel bus at "
                        f"{self.baud} bit/s, with the servos powered?"
                    ) from None
                raise DriverError(f"{exc} (joints 1..{j} answered)") from None
            expected = dxl.MODELS[want].number
            if number != expected:
                raise DriverError(
                    f"{self.port_name}: {self._bus.servo(j)} is model number {number} "
                    f"({dxl.model_name(number)}); the cell ({self.cell.source}: driver.models) "
                    f"says {want} (model number {expected})"
                )

    def _configure(self, j: int) -> bool:
        """Position mode and the position limits on servo j (written only where they differ);
        returns whether its torque is on."""
        torque = self._bus.read_reg(j, "torque_enable") == 1
        want = {
            "operating_mode": dxl.POSITION_MODE,
            "max_position_limit": int(self.positions_max[j]),
            "min_position_limit": int(self.positions_min[j]),
        }
        differ = {k: v for k, v in want.items() if self._bus.read_reg(j, k) != v}
        if differ and torque:
            raise DriverError(
                f"{self.port_name}: {self._bus.servo(j)} has its torque on and its "
                f"{', '.join(differ)} differ from the cell's ({differ}); these are EEPROM, "
                "writable only with the torque off: turn it off (release) and connect again"
            )
        for k, v in differ.items():
            self._bus.write_reg(j, k, v)
        return torque

    def _arm_watchdog(self) -> None:
        """Clear an expired watchdog (0) and arm it again (watchdog_s in 20 ms units)."""
        for j in range(DOF):
            self._bus.write_reg(j, "bus_watchdog", 0)
            self._bus.write_reg(j, "bus_watchdog", self._watchdog_units)
        self._last_tx = self.clock.now()

    def _close(self) -> None:
        self._bus.close()

    def _watchdog_faults(self, t: float) -> list[JointFault]:
        if not self.torque_on or t - self._last_tx < WATCHDOG_SUSPECT * self.watchdog_s:
            return []
        out = []
        for j in range(DOF):
            if self._bus.read_reg(j, "bus_watchdog") == 0xFF:  # −1: it expired
                out.append(
                    JointFault(
                        j + 1,
                        "watchdog",
                        f"id {self.params.ids[j]}: no "
                        f"instruction for {t - self._last_tx:.3f} s ≥ "
                        f"{self._watchdog_units * dxl.WATCHDOG_UNIT_S:g} s; the "
                        "servo holds until hold()",
                    )
                )
        return out

    def _read(self) -> JointState:
        t = self.clock.now()
        faults = self._watchdog_faults(t)
        data, errors, why = self._bus.sync_read()
        self._last_tx = t
        raw = np.zeros((3, DOF))
        torque_on = self.torque_on
        for j, block in enumerate(data):
            if block is None:
                raw[2, j] = np.nan
                faults.append(
                    JointFault(j + 1, "lost feedback", f"id {self.params.ids[j]}: {why[j]}")
                )
                continue
            raw[:, j] = (
                int.from_bytes(block[0:2], "little", signed=True),
                int.from_bytes(block[2:6], "little", signed=True),
                int.from_bytes(block[6:10], "little", signed=True),
            )
            if errors[j] & dxl.ALERT:
                status = self._bus.block(j, *dxl.STATUS_BLOCK)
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
        self._bus.sync_write_goal([round(x) for x in dxl.ticks_from_q(q, self.params)])
        self._last_tx = t

    def _hold(self) -> None:
        data, _, why = self._bus.sync_read()
        lost = [f"{self._bus.servo(j)}: {why[j]}" for j, b in enumerate(data) if b is None]
        if lost:
            raise DriverError(
                f"{self.port_name}: cannot hold without the present positions: " + "; ".join(lost)
            )
        for j in range(DOF):  # a watchdog that expired makes goal writes read-only
            self._bus.write_reg(j, "bus_watchdog", 0)
        self._bus.sync_write_goal(
            [int.from_bytes(b[6:10], "little", signed=True) for b in data if b is not None]
        )
        for j in range(DOF):
            self._bus.write_reg(j, "torque_enable", 1)
        self._arm_watchdog()

    def _release(self) -> None:
        for j in range(DOF):
            self._bus.write_reg(j, "torque_enable", 0)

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
            _, error = self._bus.txrx(j, "a reboot", self._bus.ph.reboot)
            self._bus.check_status(j, "a reboot", error)
            self._bus.txrx(j, "a ping after the reboot", self._bus.ph.ping, tries=REBOOT_PINGS)
        self.torque_on = False
        self._arm_watchdog()
