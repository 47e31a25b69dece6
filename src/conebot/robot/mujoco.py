"""The MuJoCo twin as a driver: the cell's physics in the closed loop, with faults to inject.

The model is :func:`conebot.export.mjcf.servo_model`, the one ``conebot simulate`` runs:
torque-limited position servos, explicit Euler at 1 ms. The physics advances lazily: every
:meth:`~MujocoDriver.read`, :meth:`~MujocoDriver.command`, :meth:`~MujocoDriver.hold` and
:meth:`~MujocoDriver.release` first steps it up to the clock's time (a
:class:`~conebot.robot.clock.ManualClock` runs the loop and the physics in lock step). A
command's set point is interpolated over the cycle from the change of its velocity
feed-forward; the watchdog is the driver protocol's rule; readings come ``latency_s`` late,
with noise and an encoder's quantisation; contacts and clipped servo forces are reported as
faults, and :meth:`~MujocoDriver.inject` adds more (:mod:`conebot.robot.mujoco_faults`).

The rules and what they were measured to do: ``docs/robot.md``, "The MuJoCo twin in the loop".
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from conebot._validate import FloatArray, check_array
from conebot.dynamics.rnea import gravity_torque, inverse_dynamics, require_dynamics
from conebot.errors import InputError
from conebot.export.mjcf import KP_NM_RAD, KV_NM_S_RAD, mujoco_module, servo_model
from conebot.model.cell import Cell
from conebot.robot.clock import Clock, ManualClock
from conebot.robot.driver import DOF, BaseDriver, JointFault, JointState
from conebot.robot.ideal import cell_limits
from conebot.robot.mujoco_faults import INJECTABLE, InjectedFaults

TICKS_PER_REV = 4096
"""Encoder resolution of the twin by default: a Dynamixel X servo's 4096 ticks a turn."""
TICKS_MAX = 1 << 24
LATENCY_MAX_S = 1.0
"""Longest read latency the twin keeps a history for [s]."""
STEP_RTOL = 1e-6
"""A clock time within this fraction of a step of a step's time is on it (the sum of
periods of a :class:`ManualClock` carries round-off)."""


@dataclass(frozen=True, slots=True)
class _Frame:
    """A state the physics reached, and the servo's control on it then (before any command
    at that instant: what a reading measures before the loop writes)."""

    t: float
    q: FloatArray
    qd: FloatArray
    u: FloatArray  # the control [N·m]
    force: FloatArray  # u − kp·q − kv·q̇, before the clip [N·m]
    limit: FloatArray  # the clip [N·m]
    version: int  # of the set point u was made from


class MujocoDriver(BaseDriver):
    """The physics twin behind the driver protocol (see the module docstring).

    Args:
        cell: The cell; its arm needs an inertial model (limits, rate and watchdog from
            ``cell.driver``, torque limits from ``arm.dynamics``).
        clock: The clock the physics follows (default: a :class:`ManualClock`).
        q0: Where the arm is at connect (4,) [rad], at rest; default the home station.
        kp: Servo position gain of every joint [N·m/rad] (``conebot simulate``'s by default).
        kv: Servo velocity gain of every joint [N·m·s/rad].
        feedforward: Add the inverse-dynamics torque of the command (as ``simulate``'s
            ``"ff"``); False: the servos alone.
        ticks_per_rev: Encoder ticks a turn, readings are multiples of 2π/ticks (0: none).
        noise_rad: Standard deviation of the angle noise before quantisation [rad], ≥ 0.
        rng: The generator of that noise (required when ``noise_rad > 0``).
        latency_s: A reading is the state this long ago [s], 0..:data:`LATENCY_MAX_S`.
        payload_kg: The cone's mass at connect [kg] (default: the empty cone).

    Raises:
        InputError: No MuJoCo, no inertial model, or an argument out of its range.

    Example:
        >>> from conebot.config import load_cell
        >>> cell = load_cell("compact")
        >>> with MujocoDriver(cell) as d:
        ...     d.hold(); d.clock.advance(0.5)
        ...     bool(np.abs(d.read().q - cell.station("home").q).max() < 1e-3)
        True
    """

    name = "mujoco"

    def __init__(
        self,
        cell: Cell,
        *,
        clock: Clock | None = None,
        q0: FloatArray | None = None,
        kp: float = KP_NM_RAD,
        kv: float = KV_NM_S_RAD,
        feedforward: bool = True,
        ticks_per_rev: int = TICKS_PER_REV,
        noise_rad: float = 0.0,
        rng: np.random.Generator | None = None,
        latency_s: float = 0.0,
        payload_kg: float | None = None,
    ) -> None:
        p = cell.driver
        super().__init__(cell_limits(cell), p.rate_hz, p.watchdog_s)
        where = "mujoco driver"
        if not (isinstance(ticks_per_rev, int) and 0 <= ticks_per_rev <= TICKS_MAX):
            raise InputError.invalid(
                "ticks_per_rev", ticks_per_rev, f"an integer 0..{TICKS_MAX}", where
            )
        if not (math.isfinite(noise_rad) and noise_rad >= 0):
            raise InputError.invalid("noise_rad", noise_rad, "finite and ≥ 0 [rad]", where)
        if noise_rad > 0 and not isinstance(rng, np.random.Generator):
            raise InputError.invalid("rng", rng, "a numpy Generator when noise_rad > 0", where)
        if not (math.isfinite(latency_s) and 0 <= latency_s <= LATENCY_MAX_S):
            raise InputError.invalid("latency_s", latency_s, f"0..{LATENCY_MAX_S:g} [s]", where)
        self._mj = mujoco_module()
        dyn = require_dynamics(cell.arm)
        self.cell = cell
        self.clock: Clock = clock if clock is not None else ManualClock()
        self.model: Any = servo_model(cell, payload_kg, kp, kv)
        self.data: Any = None
        self.kp, self.kv, self.feedforward = float(kp), float(kv), bool(feedforward)
        self.ticks_per_rev, self.noise_rad, self.latency_s = ticks_per_rev, noise_rad, latency_s
        self._rng = rng
        self._dt = float(self.model.opt.timestep)
        self._accel_max = np.array(cell.arm.limits.acceleration, dtype=np.float64)
        self._cone = self.model.body("cone").id
        self._r2 = 0.4 * dyn.payload.radius**2
        self.payload_kg = 0.0
        self.set_payload(dyn.payload.cone_mass if payload_kg is None else payload_kg)
        home = cell.station("home").q
        self._q0 = (
            np.array(home, dtype=np.float64)
            if q0 is None
            else check_array(q0, 4, "q0").reshape(4).copy()
        )
        self._names = [self.model.geom(i).name for i in range(self.model.ngeom)]
        self._faults = InjectedFaults(
            self.model, (b.name for b in cell.geometry.boxes), dyn.torque_max
        )
        self._frames: deque[_Frame] = deque(maxlen=math.ceil(latency_s / self._dt) + 2)
        self._sp_q, self._sp_qd, self._sp_t = self._q0.copy(), np.zeros(DOF), 0.0
        self._ff, self._sp_qdd = np.zeros(DOF), np.zeros(DOF)
        self._t0, self._k, self._version = 0.0, 0, 0
        self._t_cmd: float | None = None  # last command while streaming (the watchdog armed)
        self._tripped: float | None = None  # when the watchdog froze the set point
        self._last: JointState | None = None
        self._recent: deque[tuple[float, str, str, float]] = deque()  # contacts, time order
        self._contacts: dict[tuple[str, str], tuple[float, float]] = {}  # first time, deepest
        self.commands = 0

    @property
    def t_s(self) -> float:
        """Time of the physics' state on the driver's clock [s] (at most a step behind it)."""
        return self._t0 + self._k * self._dt

    def set_payload(self, kg: float) -> None:
        """The cone's mass from now on [kg], ≥ 0 (the executor grows it as portions are served).

        The feed-forward of the following commands uses it too.
        """
        if not (math.isfinite(kg) and kg >= 0):
            raise InputError.invalid("payload_kg", kg, "finite and ≥ 0 [kg]", "mujoco driver")
        self.payload_kg = float(kg)
        self.model.body_mass[self._cone] = self.payload_kg
        self.model.body_inertia[self._cone] = self._r2 * self.payload_kg

    def inject(
        self,
        kind: str,
        *,
        joint: int = 0,
        factor: float = 4.0,
        frames: int = 1,
        fixture: str = "",
        center_m: FloatArray | None = None,
    ) -> None:
        """Inject a fault from now on (what each does: :mod:`conebot.robot.mujoco_faults`).

        Args:
            kind: One of :data:`~conebot.robot.mujoco_faults.INJECTABLE`.
            joint: The joint, 1..4 (``"stalled"``, ``"saturated"``).
            factor: The torque limit is divided by this, ≥ 1 (``"saturated"``).
            frames: How many readings are lost, ≥ 1 (``"lost feedback"``).
            fixture: The name of the box to move (``"collision"``).
            center_m: Where its centre goes (3,) [m] (``"collision"``).

        Raises:
            InputError: An unknown kind, joint or fixture, or a value out of its range.
            DriverError: Not connected.
        """
        if kind not in INJECTABLE:
            raise InputError.invalid("kind", kind, ", ".join(INJECTABLE), "mujoco driver inject")
        self._need()
        self._advance()
        self._faults.inject(
            kind,
            self.data.qpos,
            joint=joint,
            factor=factor,
            frames=frames,
            fixture=fixture,
            center_m=center_m,
        )

    def clear(self) -> None:
        """Remove every injected fault: joints free, torque limits and fixtures restored."""
        if self.connected:
            self._advance()
        self._faults.clear()

    # -- the physics ---------------------------------------------------------------------

    def _control(self, t: float) -> FloatArray:
        """The servo's control u at time t (force = u − kp·q − kv·q̇; 0 with torque off)."""
        if not self.torque_on:
            return np.zeros(DOF)
        dt = t - self._sp_t
        da = min(dt, self.period_s)  # accelerating for one cycle at most, then at its speed
        sp = self._sp_q + self._sp_qd * dt + self._sp_qdd * (da * (dt - 0.5 * da))
        out: FloatArray = self._ff + self.kp * sp + self.kv * (self._sp_qd + self._sp_qdd * da)
        return out

    def _record(self) -> None:
        d, t = self.data, self.t_s
        q, qd, u = d.qpos.copy(), d.qvel.copy(), self._control(t)
        force = u - self.kp * q - self.kv * qd if self.torque_on else u
        self._frames.append(_Frame(t, q, qd, u, force, self._faults.limit, self._version))

    def _advance(self) -> None:
        """Step the physics up to the clock's time (the watchdog and the faults on the way)."""
        target = math.floor((self.clock.now() - self._t0) / self._dt + STEP_RTOL)
        mj, m, d = self._mj, self.model, self.data
        while self._k < target:
            t = self.t_s
            if self._t_cmd is not None and t - self._t_cmd > self.watchdog_s:
                self._stay()  # the servo holds where the arm is, by itself
                self._tripped = t
            fr = self._frames[-1]  # the state at t; a command since then changed the control
            d.ctrl[:] = fr.u if fr.version == self._version else self._control(t)
            mj.mj_step(m, d)  # the servo and the contacts: of the state at the step's start
            for j, qj in self._faults.stalled.items():
                d.qpos[j], d.qvel[j] = qj, 0.0
            for c in d.contact[: d.ncon] if d.ncon else ():
                g1, g2 = sorted((self._names[c.geom1], self._names[c.geom2]))
                self._recent.append((t, g1, g2, float(c.dist)))
            self._k += 1
            self._record()
        self._seen(self.t_s - self.latency_s - self._dt)  # what no reading can be older than

    def _seen(self, upto: float) -> None:
        """The contacts until ``upto`` [s] into one record per pair (bounded memory)."""
        while self._recent and self._recent[0][0] <= upto:
            t, g1, g2, dist = self._recent.popleft()
            t0, d0 = self._contacts.get((g1, g2), (t, dist))
            self._contacts[g1, g2] = (min(t0, t), min(d0, dist))

    # -- the protocol --------------------------------------------------------------------

    def _connect(self) -> None:
        if self.data is not None:  # reconnecting: the arm is where it was left
            return
        self.data = self._mj.MjData(self.model)
        self.data.qpos[:] = self._q0
        self.model.actuator_biasprm[:, 1:3] = 0.0  # the torque as found: off
        self._mj.mj_forward(self.model, self.data)
        if self.feedforward:  # the compiled RNEA loads now (≈0.7 s), not at the first command
            inverse_dynamics(self.cell.arm, self._q0, np.zeros(DOF), np.zeros(DOF), 0.0)
        self._t0, self._k = self.clock.now(), 0
        self._record()

    def _close(self) -> None:
        pass

    def _read(self) -> JointState:
        self._advance()
        if self._faults.lost and self._last is not None:
            self._faults.lost -= 1
            last = self._last
            lost = JointFault(0, "lost feedback", f"the reading of t = {last.t_s:.3f} s repeated")
            return JointState(last.t_s, last.q, last.qd, last.effort, (lost,), last.torque_on)
        fr = self._frames[0]
        for f in reversed(self._frames):
            if f.t <= self.clock.now() - self.latency_s + STEP_RTOL * self._dt:
                fr = f
                break
        q = fr.q.copy()
        if self.noise_rad > 0 and self._rng is not None:
            q += self._rng.normal(0.0, self.noise_rad, DOF)
        if self.ticks_per_rev:
            res = 2 * math.pi / self.ticks_per_rev
            q = np.round(q / res) * res
        force = fr.force
        effort = np.clip(force, -fr.limit, fr.limit)
        faults = [
            JointFault(
                j + 1,
                "saturated",
                f"servo force {force[j]:.4g} N·m clipped at ±{fr.limit[j]:.4g} N·m",
            )
            for j in range(DOF)
            if abs(force[j]) > fr.limit[j]
        ]
        if self._tripped is not None and fr.t >= self._tripped:
            faults.append(
                JointFault(
                    0,
                    "watchdog",
                    f"no command for over {self.watchdog_s:g} s "
                    f"(held since t = {self._tripped:.3f} s; hold() to resume)",
                )
            )
        self._seen(fr.t)  # (later ones, within the latency, are for a later reading)
        faults += [
            JointFault(
                0,
                "collision",
                f"{g1} touches {g2} from t = {t0:.3f} s, {max(0.0, -dist) * 1e3:.2f} mm deep",
            )
            for (g1, g2), (t0, dist) in self._contacts.items()
        ]
        self._contacts = {}
        state = JointState(fr.t, q, fr.qd.copy(), effort, tuple(faults), self.torque_on)
        self._last = state
        return state

    def _command(self, q: FloatArray, qd_ff: FloatArray) -> None:
        self._advance()
        if self._tripped is not None:  # the watchdog holds the arm until hold()
            return
        t = self.clock.now()
        qdd = np.zeros(DOF)
        if self._t_cmd is not None and t > self._t_cmd:
            qdd = np.clip(
                (qd_ff - self._sp_qd) / (t - self._t_cmd), -self._accel_max, self._accel_max
            )
        if self.feedforward:
            self._ff = inverse_dynamics(self.cell.arm, q, qd_ff, qdd, self.payload_kg)
        self._sp_qdd = qdd
        # a set point is where the arm is to be at the end of this cycle (the next reading),
        # as the ideal driver puts it: the reference reaches q one period from now
        self._sp_q, self._sp_qd, self._sp_t = q.copy(), qd_ff.copy(), t + self.period_s
        self._t_cmd = t
        self._version += 1
        self.commands += 1

    def _stay(self) -> None:
        """Set point: the present position, at rest, with the gravity feed-forward."""
        q = self.data.qpos.copy()
        self._sp_q, self._sp_t = q, self.t_s
        self._sp_qd, self._sp_qdd = np.zeros(DOF), np.zeros(DOF)
        self._ff = (
            gravity_torque(self.cell.arm, q, self.payload_kg) if self.feedforward else np.zeros(DOF)
        )
        self._t_cmd = None
        self._version += 1

    def _hold(self) -> None:
        self._advance()
        self._stay()
        self._tripped = None
        self.model.actuator_biasprm[:, 1:3] = [-self.kp, -self.kv]

    def _release(self) -> None:
        self._advance()
        self._t_cmd = None
        self._version += 1
        self.model.actuator_biasprm[:, 1:3] = 0.0  # no spring, no damper: the force is 0
