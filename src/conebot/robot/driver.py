"""The driver protocol: what every arm backend (ideal, MuJoCo twin, Dynamixel) implements.

A driver is the only thing in conebot that knows where the arm is. Five calls, after
ros2_control's hardware interfaces: :meth:`Driver.connect` (the torque stays as found),
:meth:`Driver.hold`, :meth:`Driver.command` (one cycle's set point, refused outside
:attr:`Driver.limits`, never clamped), :meth:`Driver.release`, :meth:`Driver.close`. Each cycle
is read → decide → write: :meth:`Driver.read` gives a :class:`JointState`, the caller writes one
command. **The watchdog rule**: without a command for :attr:`Driver.watchdog_s` the arm holds
where it is by itself. A joint's faults are :class:`JointFault` records; an arm that cannot be
reached raises :class:`DriverError`. SI units; joints are numbered 1..4 in messages.

Each call's rules: ``docs/robot.md``, "The protocol".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import TracebackType
from typing import Protocol, runtime_checkable

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConebotError, InputError

DOF = 4
"""Joints every driver serves."""
FAULT_KINDS = (
    "no answer",
    "overload",
    "overheating",
    "electrical",
    "encoder",
    "input voltage",
    "stalled",
    "saturated",
    "collision",
    "lost feedback",
    "tracking",
    "watchdog",
)
"""What a :class:`JointFault` may say (hardware error bits, twin faults, the loop's own)."""


@dataclass(frozen=True, slots=True)
class JointFault:
    """A fault one joint reports.

    Attributes:
        joint: Joint number, 1..4 (0: the whole arm or bus, e.g. a collision of the cone).
        kind: One of :data:`FAULT_KINDS`.
        detail: Words for a person: the value and the limit where there are some.
    """

    joint: int
    kind: str
    detail: str = ""

    def __str__(self) -> str:
        where = f"joint {self.joint}" if self.joint else "arm"
        return f"{where}: {self.kind}" + (f" ({self.detail})" if self.detail else "")


@dataclass(frozen=True, slots=True)
class JointState:
    """One reading of the arm.

    Attributes:
        t_s: When the state was measured, on the driver's clock [s].
        q: Measured joint angles (4,) [rad] (the planning convention: DH joint variables).
        qd: Measured joint velocities (4,) [rad/s].
        effort: Joint torques (4,) [N·m]: measured or estimated from motor current.
        faults: Faults reported with this reading (empty when healthy).
        torque_on: Whether the motors are energized (holding or streaming).
    """

    t_s: float
    q: FloatArray
    qd: FloatArray
    effort: FloatArray
    faults: tuple[JointFault, ...] = ()
    torque_on: bool = False


@dataclass(frozen=True, slots=True)
class DriverLimits:
    """What a driver accepts.

    Attributes:
        position_min: Lowest set point per joint (4,) [rad].
        position_max: Highest set point per joint (4,) [rad].
        velocity_max: Largest |q̇_ff| per joint (4,) [rad/s].
        effort_max: Largest torque the motors give per joint (4,) [N·m] (inf: unknown).
    """

    position_min: FloatArray
    position_max: FloatArray
    velocity_max: FloatArray
    effort_max: FloatArray = field(default_factory=lambda: np.full(DOF, np.inf))


class DriverError(ConebotError):
    """The arm cannot be reached or is not what the cell says (port, servo id, model)."""


class DriverFault(ConebotError):  # noqa: N818 (the design's name: a fault of the arm)
    """A fault stopped the arm: built from typed fields.

    Attributes:
        faults: What was reported, one record per joint.
        t_s: When, on the driver's clock [s].
    """

    def __init__(self, faults: tuple[JointFault, ...], t_s: float) -> None:
        self.faults, self.t_s = faults, t_s
        super().__init__("; ".join(str(f) for f in faults) + f" at t = {t_s:.3f} s")


@runtime_checkable
class Driver(Protocol):
    """An arm backend (see the module docstring for the life cycle and the watchdog)."""

    name: str
    """Backend name: ``"ideal"``, ``"mujoco"``, ``"dynamixel"``."""
    rate_hz: float
    """Control rate the driver is streamed at [Hz]."""
    limits: DriverLimits
    """What :meth:`Driver.command` accepts."""
    watchdog_s: float
    """The arm holds by itself when no command came for this long [s]."""
    torque_on: bool
    """Whether the motors are energized (after :meth:`Driver.hold`, until
    :meth:`Driver.release`)."""

    def connect(self) -> None:
        """Open the connection and read the first state (torque as found)."""

    def close(self) -> None:
        """End the connection (idempotent)."""

    def read(self) -> JointState:
        """The arm's state now (raises :class:`DriverError` if it cannot be read)."""

    def command(self, q: FloatArray, qd_ff: FloatArray) -> None:
        """One cycle's set point: position (4,) [rad], velocity feed-forward (4,) [rad/s]."""

    def hold(self) -> None:
        """Torque on, servo to the present position."""

    def release(self) -> None:
        """Torque off."""

    def __enter__(self) -> Driver: ...

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None: ...


JUMP_PERIODS = 2.0
"""A set point may be at most this many control periods of the joint's top speed from the last
one (or from where the arm held): a step beyond is refused, never streamed."""
JUMP_MIN_RAD = 0.02
"""...or this far [rad], whichever is more (the start of a plan within a station tolerance)."""


def check_step(limits: DriverLimits, last: FloatArray, q: FloatArray, period_s: float) -> None:
    """Refuse a set point that jumps from the last: more than :data:`JUMP_PERIODS` periods at
    the joint's velocity limit (and :data:`JUMP_MIN_RAD`) away.

    Raises:
        InputError: Naming the joint, the step and the largest allowed.
    """
    step = np.abs(np.asarray(q, dtype=np.float64) - last)
    bound = np.maximum(limits.velocity_max * period_s * JUMP_PERIODS, JUMP_MIN_RAD)
    over = np.flatnonzero(step > bound)
    if over.size:
        j = int(over[0])
        raise InputError.invalid(
            f"q[{j + 1}]",
            float(q[j]),
            f"within {bound[j]:.4g} rad of the "
            f"last set point {float(last[j]):.6g} (a step of "
            f"{step[j]:.4g} rad is a jump)",
            "driver command",
        )


def check_command(limits: DriverLimits, q: FloatArray, qd_ff: FloatArray) -> None:
    """Refuse a set point a driver must not be given (shape, finite, within the limits).

    Raises:
        InputError: Naming the joint, the value and the allowed range.
    """
    q, qd_ff = np.asarray(q, dtype=np.float64), np.asarray(qd_ff, dtype=np.float64)
    for name, v in (("q", q), ("qd_ff", qd_ff)):
        if v.shape != (DOF,):
            raise InputError.invalid(name, v.tolist(), f"{DOF} numbers", "driver command")
    for j in range(DOF):
        lo, hi = float(limits.position_min[j]), float(limits.position_max[j])
        if not (math.isfinite(q[j]) and lo <= q[j] <= hi):
            raise InputError.invalid(
                f"q[{j + 1}]", float(q[j]), f"{lo:.6g}..{hi:.6g} [rad]", "driver command"
            )
        vmax = float(limits.velocity_max[j])
        if not (math.isfinite(qd_ff[j]) and abs(qd_ff[j]) <= vmax):
            raise InputError.invalid(
                f"qd_ff[{j + 1}]", float(qd_ff[j]), f"|q̇| ≤ {vmax:.6g} [rad/s]", "driver command"
            )


class BaseDriver:
    """Shared plumbing: the context manager, the torque state, command checks.

    Subclasses implement ``_connect``, ``_close``, ``_read``, ``_command``, ``_hold`` and
    ``_release``; the public methods check the life cycle (a command before :meth:`BaseDriver.hold`,
    or any call before :meth:`connect`, raises :class:`DriverError`).
    """

    name = "base"

    def __init__(self, limits: DriverLimits, rate_hz: float, watchdog_s: float) -> None:
        if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 2000.0):
            raise InputError.invalid("rate_hz", rate_hz, "1..2000 [Hz]", "driver")
        if not (math.isfinite(watchdog_s) and watchdog_s > 0):
            raise InputError.invalid("watchdog_s", watchdog_s, "> 0 [s]", "driver")
        self.limits, self.rate_hz, self.watchdog_s = limits, float(rate_hz), float(watchdog_s)
        self.connected = False
        self.torque_on = False
        self._last_set: FloatArray | None = None

    @property
    def period_s(self) -> float:
        """One control cycle [s]."""
        return 1.0 / self.rate_hz

    def __enter__(self) -> BaseDriver:
        self.connect()
        return self

    def __exit__(
        self, et: type[BaseException] | None, ev: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def _need(self, torque: bool = False) -> None:
        if not self.connected:
            raise DriverError(f"{self.name} driver: not connected (call connect() first)")
        if torque and not self.torque_on:
            raise DriverError(f"{self.name} driver: torque is off (call hold() before command())")

    def connect(self) -> None:
        """Open the connection and read the first state (torque as found)."""
        if not self.connected:
            self._connect()
            self.connected = True

    def close(self) -> None:
        """End the connection (idempotent)."""
        if self.connected:
            self.connected = False
            self._close()

    def read(self) -> JointState:
        """The arm's state now."""
        self._need()
        return self._read()

    def command(self, q: FloatArray, qd_ff: FloatArray) -> None:
        """One cycle's set point (checked against ``limits`` and for jumps:
        :func:`check_step`)."""
        self._need(torque=True)
        check_command(self.limits, q, qd_ff)
        qa = np.asarray(q, dtype=np.float64)
        if self._last_set is not None:
            check_step(self.limits, self._last_set, qa, self.period_s)
        self._command(qa, np.asarray(qd_ff, dtype=np.float64))
        self._last_set = qa.copy()

    def hold(self) -> None:
        """Torque on, servo to the present position."""
        self._need()
        self._hold()
        self.torque_on = True
        self._last_set = self._read().q.copy()

    def release(self) -> None:
        """Torque off."""
        self._need()
        self._release()
        self.torque_on = False
        self._last_set = None

    def _connect(self) -> None:
        raise NotImplementedError

    def _close(self) -> None:
        raise NotImplementedError

    def _read(self) -> JointState:
        raise NotImplementedError

    def _command(self, q: FloatArray, qd_ff: FloatArray) -> None:
        raise NotImplementedError

    def _hold(self) -> None:
        raise NotImplementedError

    def _release(self) -> None:
        raise NotImplementedError
