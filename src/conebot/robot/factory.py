"""Making a driver by name: ``ideal``, ``mujoco`` or ``dynamixel`` (the command line's choice).

The twin's and the ideal arm's position can be kept in a file (``state_path``) so that a
process that is killed and restarted finds the arm where it left it, as it would find a real
arm; real motors say where they are themselves.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from conebot.errors import InputError
from conebot.model.cell import Cell
from conebot.robot.clock import Clock
from conebot.robot.driver import Driver
from conebot.robot.ideal import IdealDriver, PositionFile

DRIVERS = ("ideal", "mujoco", "dynamixel")
"""The backends by name."""
SIMULATED = ("ideal", "mujoco")
"""Backends that run on any clock (faster than real time too)."""


def make_driver(
    kind: str,
    cell: Cell,
    clock: Clock,
    *,
    port: str | None = None,
    baud: int | None = None,
    state_path: str | Path | None = None,
    **options: Any,
) -> Driver:
    """A driver of the given kind for the cell, not yet connected.

    Args:
        kind: One of :data:`DRIVERS`.
        cell: The cell (limits, ``[driver]`` settings).
        clock: The clock (a :class:`~conebot.robot.clock.WallClock` at speed 1 for motors).
        port: The serial port (Dynamixel only; required there).
        baud: The bus speed (Dynamixel; default the cell's).
        state_path: Where a simulated arm keeps its position across processes.
        **options: Passed to the backend (e.g. the twin's ``noise_rad``).

    Raises:
        InputError: An unknown kind, or a port missing for (or given to) a backend.

    Example:
        >>> from conebot.config import load_cell
        >>> from conebot.robot.clock import ManualClock
        >>> make_driver("ideal", load_cell("compact"), ManualClock()).name
        'ideal'
    """
    if kind not in DRIVERS:
        raise InputError.invalid("driver", kind, ", ".join(DRIVERS), "argument")
    if kind == "dynamixel":
        if not port:
            raise InputError("the dynamixel driver needs a serial port (e.g. /dev/ttyUSB0)")
        from conebot.robot.dynamixel import DynamixelDriver

        return DynamixelDriver(cell, port, baud=baud, clock=clock, **options)  # type: ignore[no-any-return]
    if port:
        raise InputError.invalid(
            "port", port, "no port: the port is for the dynamixel driver", "argument"
        )
    if kind == "ideal":
        return IdealDriver(cell, clock=clock, state_path=state_path, **options)
    from conebot.robot.mujoco import MujocoDriver

    q0 = None
    if state_path is not None:
        memory = PositionFile(state_path)
        q0 = memory.read()
        memory.close()
    return MujocoDriver(cell, clock=clock, q0=q0, **options)  # type: ignore[no-any-return]
