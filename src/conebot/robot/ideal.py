"""The ideal driver: the arm is exactly where it was last commanded (today's behaviour).

For demos and fast tests. ``read()`` returns the last set point as the measured position and
its feed-forward as the velocity (0 once no command came for ``watchdog_s``: it never moves
by itself); effort is reported as 0 (no model of the motors). Before the first command the arm
is where it was placed (``q0``, the home station by default) — or, with ``state_path``, where
the last process that drove it left it: the file keeps the position across a crash, as a
real arm stays where it stopped. Faults can be injected (:meth:`IdealDriver.inject`).
"""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

import numpy as np

from conebot._validate import FloatArray, check_array
from conebot.model.cell import Cell
from conebot.robot.clock import Clock, ManualClock
from conebot.robot.driver import DOF, BaseDriver, DriverError, DriverLimits, JointFault, JointState

_RECORD = struct.Struct("<4d")


def cell_limits(cell: Cell) -> DriverLimits:
    """The set points a cell's arm accepts: its joint limits, velocity limits and motor torque.

    Example:
        >>> from conebot.config import load_cell
        >>> float(cell_limits(load_cell("compact")).effort_max[0])
        12.0
    """
    lim = cell.arm.limits
    dyn = cell.arm.dynamics
    effort = (
        np.full(DOF, np.inf)
        if dyn is None
        else np.array([m.torque_max for m in dyn.motors], dtype=np.float64)
    )
    return DriverLimits(
        np.array(lim.position_min, dtype=np.float64),
        np.array(lim.position_max, dtype=np.float64),
        np.array(lim.velocity, dtype=np.float64),
        effort,
    )


class PositionFile:
    """Where the ideal arm is, kept in a 32-byte file (4 float64) rewritten in place.

    One ``pwrite`` per command (no rename: a killed process leaves the last whole record).

    Args:
        path: The file (created when missing).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise DriverError(
                f"ideal driver: cannot open its position file {self.path}: {exc.strerror}"
            ) from None

    def read(self) -> FloatArray | None:
        """The kept position (4,) [rad], or None when the file holds none."""
        raw = os.pread(self._fd, _RECORD.size, 0)
        if len(raw) != _RECORD.size:
            return None
        q = np.array(_RECORD.unpack(raw), dtype=np.float64)
        return q if bool(np.all(np.isfinite(q))) else None

    def write(self, q: FloatArray) -> None:
        """Keep ``q`` (4,) [rad]."""
        os.pwrite(self._fd, _RECORD.pack(*(float(x) for x in q)), 0)

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class IdealDriver(BaseDriver):
    """Position = command (see the module docstring).

    Args:
        cell: The cell (limits, rate and watchdog from ``cell.driver``).
        clock: The clock stamping each state (default: a :class:`ManualClock`).
        q0: Where the arm is at connect (4,) [rad]; default the home station.
        state_path: A file that keeps the arm's position across processes (read at connect
            when it holds a position within the joint limits, written at every command).

    Example:
        >>> from conebot.config import load_cell
        >>> cell = load_cell("compact")
        >>> q = cell.station("home").q + [0.01, 0, 0, 0]
        >>> with IdealDriver(cell) as d:
        ...     d.hold(); d.command(q, np.zeros(4))
        ...     bool(np.all(d.read().q == q))
        True
    """

    name = "ideal"

    def __init__(
        self,
        cell: Cell,
        *,
        clock: Clock | None = None,
        q0: FloatArray | None = None,
        state_path: str | Path | None = None,
    ) -> None:
        p = cell.driver
        super().__init__(cell_limits(cell), p.rate_hz, p.watchdog_s)
        self.clock = clock if clock is not None else ManualClock()
        home = cell.station("home").q
        self._q = (
            np.array(home, dtype=np.float64)
            if q0 is None
            else check_array(q0, 4, "q0").reshape(4).copy()
        )
        self._qd = np.zeros(DOF)
        self._faults: tuple[JointFault, ...] = ()
        self._last_cmd = -math.inf
        self._state_path = state_path
        self._store: PositionFile | None = None
        self.commands = 0

    def inject(self, *faults: JointFault) -> None:
        """Report these faults with every reading from now on (none: clear them)."""
        self._faults = tuple(faults)

    def _connect(self) -> None:
        if self._state_path is not None:
            self._store = PositionFile(self._state_path)
            kept = self._store.read()
            lim = self.limits
            if kept is not None and bool(
                np.all((kept >= lim.position_min) & (kept <= lim.position_max))
            ):
                self._q = kept
            else:
                self._store.write(self._q)

    def _close(self) -> None:
        self._qd = np.zeros(DOF)
        if self._store is not None:
            self._store.close()
            self._store = None

    def _read(self) -> JointState:
        now = self.clock.now()
        if now - self._last_cmd > self.watchdog_s:  # no command for a while: it stands still
            self._qd = np.zeros(DOF)
        return JointState(
            now, self._q.copy(), self._qd.copy(), np.zeros(DOF), self._faults, self.torque_on
        )

    def _command(self, q: FloatArray, qd_ff: FloatArray) -> None:
        self._q, self._qd = q.copy(), qd_ff.copy()
        self._last_cmd = self.clock.now()
        self.commands += 1
        if self._store is not None:
            self._store.write(self._q)

    def _hold(self) -> None:
        self._qd = np.zeros(DOF)

    def _release(self) -> None:
        self._qd = np.zeros(DOF)
