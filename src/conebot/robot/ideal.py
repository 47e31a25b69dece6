"""The ideal driver: the arm is exactly where it was last commanded (today's behaviour).

For demos and fast tests. ``read()`` returns the last set point as the measured position and
its feed-forward as the velocity; effort is reported as 0 (no model of the motors). Before the
first command the arm is where it was placed (``q0``, the home station by default). Faults
can be injected (:meth:`IdealDriver.inject`) to test what reacts to them.
"""

from __future__ import annotations

import numpy as np

from conebot._validate import FloatArray, check_array
from conebot.planning.cell import Cell
from conebot.robot.clock import Clock, ManualClock
from conebot.robot.driver import DOF, BaseDriver, DriverLimits, JointFault, JointState


def cell_limits(cell: Cell) -> DriverLimits:
    """The set points a cell's arm accepts: its joint limits, velocity limits and motor torque.

    Example:
        >>> from conebot.config import load_cell
        >>> float(cell_limits(load_cell("compact")).effort_max[0])
        12.0
    """
    lim = cell.arm.limits
    dyn = cell.arm.dynamics
    effort = (np.full(DOF, np.inf) if dyn is None
              else np.array([m.torque_max for m in dyn.motors], dtype=np.float64))  # fmt: skip
    return DriverLimits(np.array(lim.position_min, dtype=np.float64),
                        np.array(lim.position_max, dtype=np.float64),
                        np.array(lim.velocity, dtype=np.float64), effort)  # fmt: skip


class IdealDriver(BaseDriver):
    """Position = command (see the module docstring).

    Args:
        cell: The cell (limits, rate and watchdog from ``cell.driver``).
        clock: The clock stamping each state (default: a :class:`ManualClock`).
        q0: Where the arm is at connect (4,) [rad]; default the home station.

    Example:
        >>> from conebot.config import load_cell
        >>> cell = load_cell("compact")
        >>> with IdealDriver(cell) as d:
        ...     d.hold(); d.command(cell.station("cone").q, np.zeros(4))
        ...     bool(np.all(d.read().q == cell.station("cone").q))
        True
    """

    name = "ideal"

    def __init__(self, cell: Cell, *, clock: Clock | None = None,
                 q0: FloatArray | None = None) -> None:  # fmt: skip
        p = cell.driver
        super().__init__(cell_limits(cell), p.rate_hz, p.watchdog_s)
        self.clock = clock if clock is not None else ManualClock()
        home = cell.station("home").q
        self._q = (np.array(home, dtype=np.float64) if q0 is None
                   else check_array(q0, 4, "q0").reshape(4).copy())  # fmt: skip
        self._qd = np.zeros(DOF)
        self._faults: tuple[JointFault, ...] = ()
        self.commands = 0

    def inject(self, *faults: JointFault) -> None:
        """Report these faults with every reading from now on (none: clear them)."""
        self._faults = tuple(faults)

    def _connect(self) -> None:
        pass

    def _close(self) -> None:
        self._qd = np.zeros(DOF)

    def _read(self) -> JointState:
        return JointState(self.clock.now(), self._q.copy(), self._qd.copy(), np.zeros(DOF),
                          self._faults, self.torque_on)  # fmt: skip

    def _command(self, q: FloatArray, qd_ff: FloatArray) -> None:
        self._q, self._qd = q.copy(), qd_ff.copy()
        self.commands += 1

    def _hold(self) -> None:
        self._qd = np.zeros(DOF)

    def _release(self) -> None:
        self._qd = np.zeros(DOF)
