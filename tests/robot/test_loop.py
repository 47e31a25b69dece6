"""The closed loop on the ideal driver: it streams the plan it was given, stops that brake along
the path within the limits, faults and tracking errors that stop the arm at once, no bursts
after a stall, the SSM monitor fed the measured configuration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.errors import InputError
from conebot.model.kinematics import tcp_position
from conebot.planning import plan_order
from conebot.robot import DriverError, IdealDriver, JointFault, ManualClock
from conebot.robot.loop import ControlLoop, People, Reference, grown_radii
from conebot.safety.ssm import separations

CELL = load_cell("compact")
PLAN = plan_order(["vanilla", "chocolate", "mango"], CELL)
PERIOD = 1.0 / CELL.driver.rate_hz


def _driver(**kw: object) -> tuple[IdealDriver, ManualClock]:
    clock = ManualClock()
    d = IdealDriver(CELL, clock=clock, **kw)  # type: ignore[arg-type]
    d.connect()
    return d, clock


def _commands(at: dict[int, str]) -> object:
    n = [0]

    def command() -> str | None:
        n[0] += 1
        return at.get(n[0])

    return command


def test_a_whole_order_is_streamed_as_planned() -> None:
    d, clock = _driver()
    r = ControlLoop(d, CELL, clock).run(PLAN)
    assert r.outcome == "done" and r.reason == ""
    # one set point per cycle: the plan at σ = k·period (nobody near: the rate stays 1)
    k = np.arange(len(r.trace_cmd))
    want = PLAN.evaluate(np.minimum((k + 1) * PERIOD, PLAN.cycle_time_s))[0]
    np.testing.assert_allclose(r.trace_cmd, want, atol=1e-12)
    assert r.cycles == math.ceil(PLAN.cycle_time_s / PERIOD - 1e-9)
    np.testing.assert_allclose(r.state.q, PLAN.arrivals[-1][1], atol=1e-12)  # home, measured
    assert d.commands == r.cycles and np.all(r.tracking_error_max == 0.0)


def test_the_reference_is_the_plan() -> None:
    ref = Reference(PLAN)
    ts = np.concatenate(
        [
            np.random.default_rng(3).uniform(0, PLAN.cycle_time_s, 300),
            [s.start_s for s in PLAN.segments],
            [PLAN.cycle_time_s],
        ]
    )
    q, qd, _, _ = PLAN.evaluate(ts)
    for i, t in enumerate(ts):
        a, b = ref.at(float(t))
        np.testing.assert_allclose(a, q[i], atol=1e-15)
        np.testing.assert_allclose(b, qd[i], atol=1e-12)


@pytest.mark.parametrize("cycle", [60, 300, 765, 1685])  # early in moves: cone, vanilla, …
def test_a_stop_brakes_along_the_path_within_the_limits(cycle: int) -> None:
    d, clock = _driver()
    r = ControlLoop(d, CELL, clock, command=_commands({cycle: "stop"})).run(PLAN)
    assert r.outcome == "stopped" and d.torque_on
    seg = PLAN.segments[int(PLAN.segment_index(r.sigma))]
    assert seg.move is not None, "the stop came in a move"
    cmd = r.trace_cmd[cycle - 2 :]
    # on the path: every set point is the plan at some σ (the path is a straight line in q)
    lin = (cmd - seg.q_from) @ seg.move.delta / float(seg.move.delta @ seg.move.delta)
    np.testing.assert_allclose(cmd, seg.q_from + lin[:, None] * seg.move.delta, atol=1e-12)
    speed = np.linalg.norm(np.diff(tcp_position(CELL.arm, cmd), axis=0), axis=1) / PERIOD
    assert np.all(np.diff(speed[1:]) <= 1e-9) and speed[-1] < 1e-2 * speed[1]
    # braking rate from the limits (ISO/TS 15066 braking as the monitor's doc states it):
    # β = (factor − 1)·a_s / ṡ_peak with a_s = min_j a_j / |Δq_j|; from rate 1 the stop takes 1/β
    a_s = min(
        a / abs(x) for a, x in zip(CELL.arm.limits.acceleration, seg.move.delta, strict=True) if x
    )
    beta = (CELL.ssm.braking_factor - 1) * a_s / seg.move.profile.peak_speed()
    stop_s = (len(cmd) - 2) * PERIOD
    assert stop_s <= 1 / beta + 2 * PERIOD
    qdd = np.diff(cmd, 2, axis=0) / PERIOD**2
    assert np.all(
        np.abs(qdd) <= CELL.ssm.braking_factor * np.array(CELL.arm.limits.acceleration) * (1 + 1e-6)
    )
    assert np.all(np.abs(np.diff(cmd, axis=0)) / PERIOD <= np.array(CELL.arm.limits.velocity))


def test_pause_brakes_and_holds_and_resume_completes() -> None:
    d, clock = _driver()
    r = ControlLoop(d, CELL, clock, command=_commands({60: "pause", 400: "resume"})).run(PLAN)
    assert r.outcome == "done"
    held = r.trace_cmd[200:390]
    assert np.ptp(held, axis=0).max() == 0.0  # still while paused
    assert r.t_s > PLAN.cycle_time_s + 2.0  # the pause took time


class _Stuck(IdealDriver):
    """Joint 2 stops following after ``at`` seconds (a stalled servo)."""

    def __init__(self, at: float, **kw: object) -> None:
        super().__init__(CELL, **kw)  # type: ignore[arg-type]
        self.at, self.q2 = at, None

    def _command(self, q: np.ndarray, qd_ff: np.ndarray) -> None:
        if self.clock.now() >= self.at:
            if self.q2 is None:
                self.q2 = float(self._q[1])
            q = q.copy()
            q[1] = self.q2
        super()._command(q, qd_ff)


def test_a_stalled_joint_stops_the_arm_in_the_first_cycle_past_the_tolerance() -> None:
    clock = ManualClock()
    d = _Stuck(2.6, clock=clock)  # during the move to vanilla
    d.connect()
    r = ControlLoop(d, CELL, clock).run(PLAN)
    assert r.outcome == "tracking" and r.faults[0].joint == 2
    assert "joint 2 tracking error" in r.reason and f"t = {r.t_s:.3f} s" in r.reason
    tol = CELL.driver.tracking_tolerance[1]
    err = np.abs(r.trace_q[:, 1] - r.trace_cmd[: len(r.trace_q), 1])
    # the error of the cycle before the stop (measured vs the set point before it) was within
    prev = np.abs(r.trace_q[-1, 1] - r.trace_cmd[-2, 1])
    assert prev <= tol < err[-1] if len(r.trace_cmd) > 1 else True
    assert abs(r.state.q[1] - r.q_cmd[1]) > tol and d.torque_on


def test_a_fault_a_joint_reports_stops_the_arm_and_names_it() -> None:
    d, clock = _driver()
    n = [0]

    def command() -> None:
        n[0] += 1
        if n[0] == 100:
            d.inject(JointFault(3, "overheating", "72 °C > 70 °C"))

    r = ControlLoop(d, CELL, clock, command=command).run(PLAN)  # type: ignore[arg-type]
    assert r.outcome == "fault" and r.cycles == 100
    assert "joint 3: overheating (72 °C > 70 °C)" in r.reason and d.torque_on


class _Lossy(IdealDriver):
    def __init__(self, lost: set[int], **kw: object) -> None:
        super().__init__(CELL, **kw)  # type: ignore[arg-type]
        self.lost, self.reads = lost, 0

    def _read(self):  # type: ignore[no-untyped-def]
        self.reads += 1
        js = super()._read()
        if self.reads in self.lost:
            return type(js)(
                js.t_s, js.q, js.qd, js.effort, (JointFault(0, "lost feedback"),), js.torque_on
            )
        return js


def test_lost_frames_are_tolerated_up_to_the_cell_s_count() -> None:
    n = CELL.driver.lost_frames_max
    clock = ManualClock()
    ok = _Lossy(set(range(50, 50 + n)), clock=clock)
    ok.connect()
    assert ControlLoop(ok, CELL, clock).run(PLAN).outcome == "done"
    bad = _Lossy(set(range(50, 51 + n)), clock=clock)
    bad.connect()
    r = ControlLoop(bad, CELL, clock).run(PLAN)
    assert r.outcome == "fault" and f"{n + 1} frames in a row" in r.reason


def test_an_emergency_stop_holds_at_once_or_cuts_the_torque() -> None:
    for cmd, torque in (("estop", True), ("release", False)):
        d, clock = _driver()
        r = ControlLoop(d, CELL, clock, command=_commands({300: cmd})).run(PLAN)
        assert r.outcome == "estopped" and r.cycles == 299 and d.torque_on is torque
        np.testing.assert_array_equal(d.read().q, r.trace_cmd[298])  # not one step further


def test_the_plan_must_start_where_the_arm_is() -> None:
    d, clock = _driver(q0=PLAN.arrivals[1][1])  # the arm stands at the cone
    with pytest.raises(DriverError, match=r"from the plan's start"):
        ControlLoop(d, CELL, clock).run(PLAN)


class _Stalling(ManualClock):
    """A host that stalls 3 s once, at 5 s."""

    def __init__(self) -> None:
        super().__init__()
        self.stalled = False

    def sleep_until(self, t: float) -> None:
        super().sleep_until(t)
        if not self.stalled and t >= 5.0:
            self.stalled = True
            self.advance(3.0)


def test_after_a_stall_the_loop_goes_on_and_never_bursts() -> None:
    clock = _Stalling()
    d = IdealDriver(CELL, clock=clock)
    d.connect()
    events: list[tuple[str, dict]] = []  # type: ignore[type-arg]
    r = ControlLoop(d, CELL, clock, on_event=lambda k, f: events.append((k, f))).run(PLAN)
    assert r.outcome == "done" and clock.stalled
    late = [f for k, f in events if k == "late"]
    assert len(late) == 1 and late[0]["late_s"] == pytest.approx(3.0, abs=PERIOD)
    # per cycle the set point moves at most one period of the plan at full rate
    step = np.abs(np.diff(r.trace_cmd, axis=0)) / PERIOD
    assert np.all(step <= np.array(CELL.arm.limits.velocity) + 1e-9)


def test_the_monitor_sees_the_measured_arm_where_it_is_nearer() -> None:
    rng = np.random.default_rng(7)
    q_plan = PLAN.arrivals[2][1]
    for _ in range(50):
        q_meas = q_plan + rng.normal(0, 0.05, 4)
        c = rng.uniform(-0.6, 0.6, (3, 3))
        r = rng.uniform(0.1, 0.3, 3)
        grown = grown_radii(CELL, q_plan, q_meas, People(c, r, np.zeros(3), ("a", "b", "c")))
        got = separations(CELL, q_plan, c, grown)
        want = np.minimum(separations(CELL, q_plan, c, r), separations(CELL, q_meas, c, r))
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_a_driver_refuses_a_jump_and_a_command_outside_the_limits() -> None:
    d, _ = _driver()
    d.hold()
    home = d.read().q
    far = home + np.array([0.0, 0.0, 0.2, 0.0])
    with pytest.raises(InputError, match=r"q\[3\] = .*\(a step of 0\.2 rad is a jump\)"):
        d.command(far, np.zeros(4))
    with pytest.raises(InputError, match=r"q\[1\] = 4\.0 is invalid; allowed: -3\.05.*\.\.3\.05"):
        d.command(np.array([4.0, *home[1:]]), np.zeros(4))
    d.release()
    with pytest.raises(DriverError, match="torque is off"):
        d.command(home, np.zeros(4))
