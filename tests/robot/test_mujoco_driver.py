"""The MuJoCo twin in the loop: the driver protocol's life cycle, a whole order streamed at the
cell's rate tracking as closely as ``conebot simulate``'s replay of the same plan on the same
servo, the encoder, noise and latency of its readings, the watchdog, and each injected fault
seen where the loop would see it.

Every stream runs on a ManualClock advanced one period per command (the physics in lock step,
faster than real time); no assertion is on wall time."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from conebot import InputError
from conebot.config import load_cell
from conebot.dynamics.feasibility import payload_schedule
from conebot.model.cell import Cell
from conebot.planning import plan_order
from conebot.robot import Driver, DriverError, JointFault, JointState, ManualClock
from conebot.robot.mujoco import MujocoDriver
from conebot.trajectory.plan import Plan

pytest.importorskip("mujoco")

ORDER = ("vanilla", "chocolate", "mango")
RES = 2 * math.pi / 4096
"""One tick of the default encoder [rad]."""


@functools.cache
def cell(name: str) -> Cell:
    return load_cell(name)


@functools.cache
def plan(name: str) -> Plan:
    return plan_order(ORDER, cell(name))


@dataclass(frozen=True)
class Ref:
    """A plan sampled at the cell's rate: times (n,), q and q̇ (n, 4), the payload (n,)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    mass: np.ndarray


@functools.cache
def ref(name: str) -> Ref:
    c, p = cell(name), plan(name)
    t = np.arange(math.floor(p.cycle_time_s * c.driver.rate_hz) + 1) / c.driver.rate_hz
    q, qd, _, _ = p.evaluate(t)
    assert c.arm.dynamics is not None
    return Ref(t, q, qd, payload_schedule(p, c.arm.dynamics.payload, t))


def driver(name: str = "compact", **kw: Any) -> tuple[MujocoDriver, ManualClock]:
    """A connected, holding twin at the plan's start."""
    clock = ManualClock()
    d = MujocoDriver(cell(name), clock=clock, q0=ref(name).q[0], **kw)
    d.connect()
    d.hold()
    return d, clock


Hook = Callable[[MujocoDriver], None]


def stream(
    d: MujocoDriver,
    clock: ManualClock,
    r: Ref,
    stop: int | None = None,
    at: dict[int, Hook] | None = None,
) -> list[JointState]:
    """The loop: per cycle sleep to t_k, read, set the payload, command the plan's (q, q̇) at
    t_{k+1} (a set point is where the arm is to be at the end of the cycle); ``at[k]`` (a
    callable taking the driver) runs after reading cycle k."""
    states = []
    for k in range(r.t.size if stop is None else stop):
        clock.sleep_until(float(r.t[k]))
        states.append(d.read())
        if at and k in at:
            at[k](d)
        d.set_payload(float(r.mass[k]))
        nxt = min(k + 1, r.t.size - 1)
        d.command(r.q[nxt], r.qd[nxt])
    return states


def errors(states: list[JointState], r: Ref) -> np.ndarray:
    """|measured − commanded| per cycle and joint (n, 4) [rad]."""
    out: np.ndarray = np.abs(np.array([s.q for s in states]) - r.q[: len(states)])
    return out


def kinds(states: list[JointState]) -> set[str]:
    return {f.kind for s in states for f in s.faults}


# -- the life cycle ----------------------------------------------------------------------


def test_the_life_cycle_is_the_protocols() -> None:
    c = cell("compact")
    d = MujocoDriver(c)
    assert isinstance(d, Driver) and d.name == "mujoco" and d.rate_hz == c.driver.rate_hz
    with pytest.raises(DriverError, match="not connected"):
        d.read()
    d.connect()
    s = d.read()
    assert not s.torque_on and s.t_s == 0.0
    with pytest.raises(DriverError, match=r"torque is off \(call hold\(\) before command\(\)\)"):
        d.command(c.station("home").q, np.zeros(4))
    d.hold()
    bad = c.station("home").q.copy()
    bad[2] = 4.0
    with pytest.raises(InputError, match=r"driver command\.q\[3\] = 4\.0 is invalid"):
        d.command(bad, np.zeros(4))
    with pytest.raises(InputError, match=r"qd_ff\[1\] = 9\.0 is invalid"):
        d.command(c.station("home").q, np.array([9.0, 0, 0, 0]))
    d.close()
    d.close()  # idempotent
    with pytest.raises(DriverError, match="not connected"):
        d.hold()


def test_refuses_bad_arguments() -> None:
    c = cell("compact")
    with pytest.raises(InputError, match=r"ticks_per_rev = -1 is invalid"):
        MujocoDriver(c, ticks_per_rev=-1)
    with pytest.raises(InputError, match=r"rng = None is invalid; allowed: a numpy Generator"):
        MujocoDriver(c, noise_rad=1e-3)
    with pytest.raises(InputError, match=r"latency_s = 2\.0 is invalid; allowed: 0\.\.1 \[s\]"):
        MujocoDriver(c, latency_s=2.0)
    with pytest.raises(InputError, match=r"kp = -1\.0 is invalid"):
        MujocoDriver(c, kp=-1.0)
    d, _ = driver()
    with pytest.raises(InputError, match=r"kind = 'melted' is invalid; allowed: stalled, "):
        d.inject("melted")
    with pytest.raises(InputError, match=r"joint = 5 is invalid; allowed: 1\.\.4"):
        d.inject("stalled", joint=5)
    with pytest.raises(
        InputError,
        match=r"fixture = 'fridge' is invalid; allowed: dispenser, "
        r"wall",
    ):
        d.inject("collision", fixture="fridge", center_m=np.zeros(3))
    with pytest.raises(InputError, match=r"payload_kg = -0\.1 is invalid"):
        d.set_payload(-0.1)


def test_holding_keeps_the_arm_still_and_release_lets_it_fall() -> None:
    d, clock = driver(ticks_per_rev=0)
    q0 = ref("compact").q[0]
    clock.advance(1.0)
    s = d.read()
    assert s.torque_on and np.abs(s.q - q0).max() < 1e-4 and np.abs(s.qd).max() < 1e-3
    assert abs(s.effort[1]) > 0.5  # the servo carries link 2 against gravity
    d.release()
    clock.advance(0.5)
    s = d.read()
    assert not s.torque_on and np.all(s.effort == 0.0)
    assert abs(s.q[1] - q0[1]) > math.radians(10)  # no torque: it falls


# -- streaming an order ----------------------------------------------------------------


@pytest.mark.parametrize("name", ["compact", "counter"])
def test_a_streamed_order_tracks_as_the_replay_does(name: str) -> None:
    """At 100 Hz with the interpolating set point and the feed-forward from successive
    commands, the twin tracks within 0.04° (compact 0.031°, counter 0.031° measured), at most
    3× the error of ``simulate``'s 1 kHz replay with the exact q̈ (compact 0.019°, counter 0.020°),
    and no fault: no clip of a motor, no contact."""
    from conebot.sim import simulate

    r = ref(name)
    d, clock = driver(name, ticks_per_rev=0)
    states = stream(d, clock, r)
    err = errors(states, r).max(axis=0)
    replay = simulate(plan(name), cell(name), "ff").tracking_error_rad
    assert np.all(err <= math.radians(0.04)), np.degrees(err)
    assert np.all(err <= 3 * replay), (np.degrees(err), np.degrees(replay))
    assert kinds(states) == set()
    assert [s.t_s for s in states] == pytest.approx(r.t.tolist(), abs=1e-9)


def test_the_servos_alone_lag_far_more() -> None:
    """Without the feed-forward the same stream lags ≥ 5× more (simulate's "pd" does too)."""
    r = ref("compact")
    ff, clock = driver(ticks_per_rev=0)
    pd, clock_pd = driver(ticks_per_rev=0, feedforward=False)
    stop = round(3.4 * cell("compact").driver.rate_hz)  # the first two moves
    e_ff = errors(stream(ff, clock, r, stop), r).max()
    e_pd = errors(stream(pd, clock_pd, r, stop), r).max()
    assert e_pd > 5 * e_ff


def test_readings_are_encoder_ticks_and_noise_is_seeded() -> None:
    r = ref("compact")
    stop = 150
    exact = stream(*driver(ticks_per_rev=0), r, stop)
    ticks = stream(*driver(), r, stop)
    qx, qt = np.array([s.q for s in exact]), np.array([s.q for s in ticks])
    np.testing.assert_allclose(qt / RES, np.round(qt / RES), rtol=0, atol=1e-9)
    assert np.abs(qt - qx).max() <= RES / 2 + 1e-12
    assert np.abs(qt - qx).max() > RES / 4  # the quantisation shows
    sigma = 1e-3
    a = stream(*driver(ticks_per_rev=0, noise_rad=sigma, rng=np.random.default_rng(7)), r, stop)
    b = stream(*driver(ticks_per_rev=0, noise_rad=sigma, rng=np.random.default_rng(7)), r, stop)
    qa = np.array([s.q for s in a])
    np.testing.assert_array_equal(qa, np.array([s.q for s in b]))  # same seed, same readings
    noise = qa - qx
    assert abs(float(noise.std()) / sigma - 1) < 0.1 and abs(float(noise.mean())) < 3e-4
    np.testing.assert_array_equal(np.array([s.qd for s in a]), np.array([s.qd for s in exact]))


def test_a_reading_is_the_state_latency_ago() -> None:
    r = ref("compact")
    lag = 3  # cycles
    latency = lag / cell("compact").driver.rate_hz
    now = stream(*driver(ticks_per_rev=0), r, 120)
    late = stream(*driver(ticks_per_rev=0, latency_s=latency), r, 120)
    for k in range(lag, 120):
        assert late[k].t_s == pytest.approx(now[k - lag].t_s, abs=1e-9)
        np.testing.assert_array_equal(late[k].q, now[k - lag].q)
        np.testing.assert_array_equal(late[k].qd, now[k - lag].qd)
        np.testing.assert_array_equal(late[k].effort, now[k - lag].effort)
    assert np.abs(late[60].q - now[60].q).max() > 1e-3  # moving: the lag shows


# -- the watchdog ----------------------------------------------------------------------


BRAKE_S = 0.3
"""Stopped after the watchdog within this [s]: measured from the compact order's fastest
instant (2.36 rad/s on joint 1): the servos brake at their limits in ~30 ms, then the arm
settles back onto the frozen set point with the overdamped servo's slow pole (kp/kv = 10/s)."""
STILL_RAD_S = 0.05


def test_a_stalled_host_leaves_the_arm_held_not_moving_on() -> None:
    c, r = cell("compact"), ref("compact")
    fastest = int(np.argmax(np.abs(r.qd).max(axis=1)))
    d, clock = driver(ticks_per_rev=0)
    stream(d, clock, r, fastest + 1)
    last = float(r.t[fastest])
    wd = c.driver.watchdog_s
    clock.sleep_until(last + wd - 0.01)
    s = d.read()
    assert "watchdog" not in kinds([s]) and np.abs(s.qd).max() > 2.0  # on the last command
    clock.sleep_until(last + wd + BRAKE_S)
    s = d.read()
    assert "watchdog" in kinds([s]) and np.abs(s.qd).max() < STILL_RAD_S
    frozen = r.q[fastest] + r.qd[fastest] * wd  # the last command, carried on for watchdog_s
    moved_on = r.q[fastest] + r.qd[fastest] * (wd + BRAKE_S)  # where it would lead by now
    assert np.abs(s.q - frozen).max() < 0.01 < 0.5 < np.abs(s.q - moved_on).max()
    d.command(r.q[fastest + 1], r.qd[fastest + 1])  # ignored until hold()
    clock.advance(1.0)
    held = d.read()
    assert "watchdog" in kinds([held]) and np.abs(held.q - s.q).max() < 0.01
    d.hold()
    clock.advance(0.01)
    assert kinds([d.read()]) == set()


def test_the_physics_does_not_depend_on_when_it_is_read() -> None:
    """The lazy stepping: one reading after a stall equals the last of many readings."""
    r = ref("compact")
    a, ca = driver(ticks_per_rev=0)
    b, cb = driver(ticks_per_rev=0)
    stream(a, ca, r, 500)
    stream(b, cb, r, 500)
    end = float(r.t[499]) + 0.6
    for t in np.arange(float(r.t[499]), end, 0.007):
        ca.sleep_until(float(t))
        a.read()
    ca.sleep_until(end)
    cb.sleep_until(end)
    sa, sb = a.read(), b.read()
    np.testing.assert_array_equal(sa.q, sb.q)
    assert sa.t_s == sb.t_s and [str(f) for f in sa.faults] == [str(f) for f in sb.faults]


# -- injected faults -------------------------------------------------------------------


def test_a_stalled_joint_is_seen_by_the_tracking_error() -> None:
    """Joint 2 jams 0.1 s into the first move: it stays where it jammed, so its tracking error
    is the plan's travel since then, past the cell's tolerance once the plan has moved that far;
    the other joints track on."""
    c, r = cell("compact"), ref("compact")
    tol = c.driver.tracking_tolerance[1]
    k_jam, stop = 10, round(1.06 * c.driver.rate_hz)
    d, clock = driver(ticks_per_rev=0)
    states = stream(d, clock, r, stop, {k_jam: lambda d: d.inject("stalled", joint=2)})
    q2 = np.array([s.q[1] for s in states[k_jam + 1 :]])
    np.testing.assert_allclose(q2, q2[0], rtol=0, atol=1e-12)  # jammed
    err = errors(states, r)
    over = np.flatnonzero(err[:, 1] > tol)
    due = np.flatnonzero(np.abs(r.q[:stop, 1] - q2[0]) > tol)
    assert over.size and over[0] == due[0] and r.t[over[0]] - r.t[k_jam] < 0.3
    assert err[:, [0, 2, 3]].max() < math.radians(1.0)


def test_a_weak_motor_reports_saturation() -> None:
    c, r = cell("compact"), ref("compact")
    stop = round(1.06 * c.driver.rate_hz)
    d, clock = driver(ticks_per_rev=0)
    states = stream(d, clock, r, stop, {0: lambda d: d.inject("saturated", joint=2, factor=10)})
    sat = [f for s in states for f in s.faults if f.kind == "saturated"]
    assert sat and sat[0].joint == 2 and "clipped at ±1.2 N·m" in sat[0].detail  # first
    assert max(abs(s.effort[1]) for s in states) <= 1.2 + 1e-12
    assert errors(states, r)[:, 1].max() > 10 * errors(states, r)[:, 0].max()
    d.clear()
    d.hold()  # (no commands since: the watchdog would say so)
    clock.advance(0.5)
    assert kinds([d.read()]) == set()


def test_lost_frames_repeat_the_last_reading_flagged() -> None:
    r = ref("compact")
    d, clock = driver()
    states = stream(d, clock, r, 40, {20: lambda d: d.inject("lost feedback", frames=3)})
    for s in states[21:24]:
        assert s.t_s == states[20].t_s and np.array_equal(s.q, states[20].q)
        assert [f.kind for f in s.faults] == ["lost feedback"]
    assert kinds(states[24:]) == set() and states[24].t_s == pytest.approx(r.t[24], abs=1e-9)


def _push(latency_s: float) -> list[list[JointFault]]:
    """From the chocolate nozzle straight on toward the dispenser column at ~0.1 m/s for 2 s:
    the collision faults of each reading."""
    from conebot.ik import ik

    c = cell("compact")
    a = c.station("chocolate").q
    b = ik(c.arm, [0.52, 0.0, 0.30], q_ref=a)[0].q  # inside the column (x from 0.44 m)
    clock = ManualClock()
    d = MujocoDriver(c, clock=clock, q0=a, ticks_per_rev=0, latency_s=latency_s)
    d.connect()
    d.hold()
    duration, n = 2.0, 201
    hits = []
    for k in range(n):
        clock.sleep_until(k / 100)
        hits.append([f for f in d.read().faults if f.kind == "collision"])
        d.command(a + (b - a) * k / (n - 1), (b - a) / duration)
    return hits


def test_a_slow_push_into_the_dispenser_is_a_collision() -> None:
    """MuJoCo's contact, reported as it happens (not only when injected), and with a read
    latency, with the reading of its time."""
    hits = _push(0.0)
    first = next(k for k, h in enumerate(hits) if h)
    assert 0 < first < len(hits) - 1 and all(hits[first:])  # from then on, every reading
    assert all(f.joint == 0 for h in hits for f in h)
    assert "cone touches dispenser" in hits[first][0].detail and "mm deep" in hits[first][0].detail
    late = _push(0.03)
    assert next(k for k, h in enumerate(late) if h) == first + 3


def test_a_fixture_moved_into_the_path_is_hit_and_cleared() -> None:
    c, r = cell("compact"), ref("compact")
    stop = round(1.06 * c.driver.rate_hz)  # home → cone
    d, clock = driver(ticks_per_rev=0)
    d.inject("collision", fixture="dispenser", center_m=c.station_tcp("cone"))
    states = stream(d, clock, r, stop)
    hit = [k for k, s in enumerate(states) if "collision" in kinds([s])]
    assert hit and 0.1 < r.t[hit[0]] < 1.06  # on the way, not at home
    assert any("dispenser" in f.detail for f in states[hit[0]].faults)
    d.clear()
    d.hold()
    clock.advance(0.1)
    d.read()  # the contacts until the fixture went back
    clock.advance(0.1)
    assert "collision" not in kinds([d.read()])
