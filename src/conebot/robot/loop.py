"""The closed loop: stream an SSM-monitored plan to a driver and read the arm back each cycle.

Every control cycle (``1 / driver.rate_hz``), as ros2_control's read → update → write:
**read** the driver's :class:`~conebot.robot.driver.JointState`; **faults** → protective stop
(the run ends ``"fault"``); **tracking** error beyond ``cell.driver.tracking_tolerance`` →
protective stop (``"tracking"``); **operator** pause, stop (category 2) or emergency stop;
**SSM** (:class:`~conebot.safety.ssm.SsmMonitor`) on the *measured* arm, each person's radius
grown by the tracking error toward them; **write** the plan at the monitor's σ.

The loop never touches a store; it reports to callbacks. It ends holding the arm (or with the
torque off after an emergency release). Each step's rules: ``docs/robot.md``, "The control
loop".
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.dynamics.payload import payload_schedule
from conebot.errors import InfeasibleError
from conebot.model.cell import Cell
from conebot.robot.clock import Clock
from conebot.robot.driver import Driver, DriverError, DriverFault, JointFault, JointState
from conebot.safety.ssm import SsmMonitor, SsmTick, separations
from conebot.trajectory.plan import Plan

PAUSED = "paused by the operator"
STOPPING = "stopped by the operator"
OUTCOMES = ("done", "stopped", "estopped", "fault", "tracking", "blocked")
"""How a run ends: the cycle completed; a controlled stop; an emergency stop; a driver fault;
a tracking error beyond tolerance; the SSM monitor blocked longer than ``max_wait_s``."""


@dataclass(frozen=True, slots=True)
class People:
    """The people the loop sees at one instant (from a vision system's newest frame).

    Attributes:
        centers: (K, 3) [m].
        radii: (K,) [m] (grown by how far each may have walked since the frame was taken).
        speeds: Their own measured speeds (K,) [m/s].
        names: (K,) names.
        stop: A reason to brake to a stop whoever is near (stale data), or "".
    """

    centers: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    radii: FloatArray = field(default_factory=lambda: np.zeros(0))
    speeds: FloatArray = field(default_factory=lambda: np.zeros(0))
    names: tuple[str, ...] = ()
    stop: str = ""


@dataclass(frozen=True, slots=True)
class LoopTick:
    """One control cycle, as the loop saw it (for a live view).

    Attributes:
        t_s: Cycle time on the driver's clock since the run started [s].
        state: The measured state.
        q_cmd: The set point written this cycle (4,) [rad].
        sigma: Plan time reached [s].
        rate: dσ/dt.
        ssm: The last SSM tick of this cycle (None before the first).
        why: Why the arm is braking or held ("" when it follows the plan).
        people: The people the loop saw this cycle.
    """

    t_s: float
    state: JointState
    q_cmd: FloatArray
    sigma: float
    rate: float
    ssm: SsmTick | None
    why: str
    people: People = field(default_factory=People)


@dataclass(frozen=True, slots=True)
class RunResult:
    """How a run ended, and what was measured.

    Attributes:
        outcome: One of :data:`OUTCOMES`.
        reason: Words for a person ("" when done).
        t_s: When it ended, since the run started [s].
        sigma: Plan time reached [s].
        state: The last measured state.
        q_cmd: The last set point (4,) [rad].
        tracking_error_max: Per joint the largest |q_measured − q_commanded| (4,) [rad].
        ssm_events: Slow-downs, stops and resumptions.
        faults: The faults that ended the run (empty otherwise).
        cycles: Control cycles run.
        trace_t: Time of each cycle (n,) [s].
        trace_q: Measured q each cycle (n, 4) [rad].
        trace_cmd: Set point each cycle (n, 4) [rad].
        trace_rate: Rate each cycle (n,).
    """

    outcome: str
    reason: str
    t_s: float
    sigma: float
    state: JointState
    q_cmd: FloatArray
    tracking_error_max: FloatArray
    ssm_events: tuple[Any, ...]
    faults: tuple[JointFault, ...]
    cycles: int
    trace_t: FloatArray
    trace_q: FloatArray
    trace_cmd: FloatArray
    trace_rate: FloatArray


class Reference:
    """The plan at one plan time, fast: one segment's move evaluated (``Plan.evaluate`` builds
    its piece table every call). The same numbers as ``plan.evaluate([σ])`` (one move's law).

    Args:
        plan: The plan.
    """

    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        self.starts = [seg.start_s for seg in plan.segments]

    def at(self, sigma: float) -> tuple[FloatArray, FloatArray]:
        """q (4,) [rad] and q̇ (4,) [rad/s] of the plan at σ [s] (clamped to the cycle)."""
        segs = self.plan.segments
        k = max(0, min(bisect.bisect_right(self.starts, sigma) - 1, len(segs) - 1))
        seg = segs[k]
        if seg.move is None:
            return np.asarray(seg.q_from, dtype=np.float64), np.zeros(4)
        t = min(max(sigma - seg.start_s, 0.0), seg.duration_s)
        q, qd, _, _ = seg.move.evaluate(np.array([t]))
        return q[0], qd[0]


def no_people(_t: float) -> People:
    """Nobody in the cell."""
    return People()


def grown_radii(cell: Cell, plan_q: FloatArray, q: FloatArray, people: People) -> FloatArray:
    """Radii [m] with which the separation at ``plan_q`` is min(at plan_q, at q) per person:
    each grows by how much nearer the measured ``q`` is to them than ``plan_q``."""
    if not len(people.radii):
        return people.radii
    d_plan = separations(cell, plan_q, people.centers, people.radii)
    d_meas = separations(cell, q, people.centers, people.radii)
    out: FloatArray = people.radii + np.maximum(0.0, d_plan - d_meas)
    return out


class ControlLoop:
    """Streams one monitored plan to a driver (see the module docstring).

    Args:
        driver: A connected driver; each run first calls
            :meth:`~conebot.robot.driver.Driver.hold` (torque on where the arm is).
        cell: The cell (SSM parameters, the tracking tolerance).
        clock: The clock the driver stamps its states with.
        people: People seen at a time [s] since the run started (default: nobody).
        command: Polled each cycle: ``"pause"``, ``"resume"``, ``"stop"``, ``"estop"``,
            ``"release"`` (an emergency stop with the torque cut), or None.
        on_tick: Called every cycle with a :class:`LoopTick`.
        on_event: Called with (kind, fields) for every SSM event and stop.
        trace: Keep per-cycle arrays in the result.
        on_read: Called with (the cycle's time since the run started [s], the reading, the
            set point it is checked against (4,) [rad]) for every reading, before the checks
            (a flight recorder: :mod:`conebot.robot.recorder`).
    """

    def __init__(
        self,
        driver: Driver,
        cell: Cell,
        clock: Clock,
        *,
        people: Callable[[float], People] = no_people,
        command: Callable[[], str | None] = lambda: None,
        on_tick: Callable[[LoopTick], None] | None = None,
        on_event: Callable[[str, dict[str, Any]], None] | None = None,
        trace: bool = True,
        on_read: Callable[[float, JointState, FloatArray], None] | None = None,
    ) -> None:
        self.driver, self.cell, self.clock = driver, cell, clock
        self.people, self.command = people, command
        self.on_tick, self.on_event, self.trace = on_tick, on_event, trace
        self.on_read = on_read
        self.tolerance = np.asarray(cell.driver.tracking_tolerance, dtype=np.float64)

    def _event(self, kind: str, **fields: Any) -> None:
        if self.on_event is not None:
            self.on_event(kind, fields)

    def run(self, plan: Plan, *, paused: bool = False) -> RunResult:
        """Run the plan from σ = 0 until it completes or a stop, fault or block ends it.

        The arm must stand where the plan starts (within the cell's station tolerance): the
        caller plans from the measured configuration.

        Raises:
            DriverError: The arm stands elsewhere than the plan's start.
        """
        d, cell, clock = self.driver, self.cell, self.clock
        state = d.read()
        q_start = plan.evaluate(np.array([0.0]))[0][0]
        off = float(np.max(np.abs(state.q - q_start)))
        if off > cell.driver.station_tolerance:
            raise DriverError(
                f"the arm is {math.degrees(off):.3f}° from the plan's start (tolerance "
                f"{math.degrees(cell.driver.station_tolerance):g}°): plan from where it is"
            )
        d.hold()  # servo to where it is (re-arms a watchdog that fired while it stood idle)
        period = 1.0 / d.rate_hz
        tick = cell.ssm.tick_s
        mon = SsmMonitor(plan, cell)
        ref = Reference(plan)
        grow = getattr(d, "set_payload", None)  # a simulated arm is told what it holds
        dyn = cell.arm.dynamics
        dyn_payload = None if dyn is None else dyn.payload
        if dyn_payload is None:
            grow = None
        t0 = clock.now()
        t_sim, k, lost = 0.0, 0, 0
        q_cmd = state.q.copy()
        err_max = np.zeros(4)
        why_hold = PAUSED if paused else ""
        stopping = False
        last: SsmTick | None = None
        tr_t: list[float] = []
        tr_q: list[FloatArray] = []
        tr_c: list[FloatArray] = []
        tr_r: list[float] = []

        def end(outcome: str, reason: str, faults: tuple[JointFault, ...] = ()) -> RunResult:
            nonlocal state
            if outcome == "release":
                outcome = "estopped"
            elif outcome == "done":
                clock.sleep_until(t0 + k * period)  # the last set point's cycle, then hold
            try:
                if d.torque_on:
                    d.hold()
                state = d.read()  # where the arm ended
            except DriverError:
                pass
            self._event("end", outcome=outcome, reason=reason, t_s=t_sim, sigma=mon.sigma)
            return RunResult(
                outcome,
                reason,
                t_sim,
                mon.sigma,
                state,
                q_cmd,
                err_max,
                tuple(mon.events),
                faults,
                k,
                np.array(tr_t),
                np.array(tr_q).reshape(-1, 4),
                np.array(tr_c).reshape(-1, 4),
                np.array(tr_r),
            )

        while True:
            t_k = t0 + k * period
            try:
                new = d.read()
            except DriverError as exc:
                return end("fault", str(exc), (JointFault(0, "no answer", str(exc)),))
            t_sim = t_k - t0
            if self.on_read is not None:
                self.on_read(t_sim, new, q_cmd)
            lost_now = any(f.kind == "lost feedback" for f in new.faults)
            hard = tuple(f for f in new.faults if f.kind != "lost feedback")
            if hard:
                state = new
                return end("fault", str(DriverFault(hard, t_sim)), hard)
            if lost_now:
                lost += 1
                if lost > cell.driver.lost_frames_max:
                    f = (JointFault(0, "lost feedback", f"{lost} frames in a row"),)
                    return end("fault", str(DriverFault(f, t_sim)), f)
            else:
                lost, state = 0, new
                err = np.abs(state.q - q_cmd)
                err_max = np.maximum(err_max, err)
                over = np.flatnonzero(err > self.tolerance)
                if over.size:
                    j = int(over[np.argmax(err[over] - self.tolerance[over])])
                    reason = (
                        f"joint {j + 1} tracking error {math.degrees(err[j]):.3f}° > "
                        f"tolerance {math.degrees(self.tolerance[j]):g}° at t = "
                        f"{t_sim:.3f} s"
                    )
                    f = (JointFault(j + 1, "tracking", reason),)
                    return end("tracking", reason, f)
            if self.trace:
                tr_t.append(t_sim)
                tr_q.append(state.q.copy())
                tr_r.append(mon.rate)
            cmd = self.command()
            if cmd in ("estop", "release"):
                if cmd == "release":
                    d.release()
                else:
                    d.hold()
                self._event("estop", t_s=t_sim, sigma=mon.sigma, release=cmd == "release")
                if self.trace:
                    tr_c.append(q_cmd.copy())
                return end(cmd if cmd == "release" else "estopped", "emergency stop")
            if cmd == "pause" and not stopping:
                why_hold = PAUSED
            elif cmd == "resume" and not stopping:
                why_hold = ""
            elif cmd == "stop" and not stopping:
                stopping, why_hold = True, STOPPING
                self._event("stopping", t_s=t_sim, sigma=mon.sigma, rate=mon.rate)
            ppl = self.people(t_sim)
            why = why_hold or ppl.stop
            radii = ppl.radii
            if len(radii) and not why and k:  # the tracking error brings the arm nearer
                radii = grown_radii(cell, q_cmd, state.q, ppl)
            try:
                while t_sim + 1e-12 < (k + 1) * period and not mon.done:
                    if why:
                        last = mon.step(t_sim, stop=why)
                    else:
                        last = mon.step(
                            t_sim, ppl.centers, radii, list(ppl.speeds), list(ppl.names)
                        )
                    t_sim += tick
                    if last.event is not None:
                        ev = last.event
                        self._event(
                            "ssm",
                            event=ev.kind,
                            t_s=ev.t_s,
                            plan_time_s=ev.plan_time_s,
                            separation_m=ev.separation_m,
                            protective_m=ev.protective_distance_m,
                            who=ev.obstacle,
                        )
            except InfeasibleError as exc:
                return end("blocked", str(exc))
            q_cmd, qd_ref = ref.at(mon.sigma)
            if grow is not None and dyn_payload is not None:  # the twin carries the cone as filled
                grow(float(payload_schedule(plan, dyn_payload, [mon.sigma])[0]))
            d.command(q_cmd, qd_ref * mon.rate)
            if self.trace:
                tr_c.append(q_cmd.copy())
            if self.on_tick is not None:
                self.on_tick(LoopTick(t_sim, state, q_cmd, mon.sigma, mon.rate, last, why, ppl))
            k += 1
            if stopping and mon.rate == 0.0:
                return end("stopped", "stopped by the operator")
            if mon.done:
                return end("done", "")
            clock.sleep_until(t0 + k * period)
            late = clock.now() - (t0 + k * period)
            if late > period:  # the host stalled: go on from now, never catch up in a burst
                t0 += late
                self._event("late", t_s=t_sim, late_s=late)


def tracking_summary(result: RunResult) -> Sequence[float]:
    """Per joint the largest tracking error of a run [deg] (for reports)."""
    return [math.degrees(float(x)) for x in result.tracking_error_max]
