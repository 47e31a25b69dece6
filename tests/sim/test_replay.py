"""The physics twin: every shipped cell's three-flavor order replayed in MuJoCo meets the goals;
servos alone do not; an unchecked plan on weak motors saturates; MuJoCo's contacts are reported."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

from conebot import InputError
from conebot.config import load_cell
from conebot.model.arm import Arm
from conebot.model.cell import Cell
from conebot.model.shapes import Box
from conebot.planning import plan_order
from conebot.trajectory.plan import Plan

pytest.importorskip("mujoco")
from conebot.sim import simulate

ORDER = ("vanilla", "chocolate", "mango")
GOAL_TRACKING_RAD = 1e-3
GOAL_TILT_DEG = 0.01
GOAL_ACCEL_RTOL = 0.05


@functools.cache
def cell(name: str) -> Cell:
    return load_cell(name)


@functools.cache
def plan(name: str) -> Plan:
    return plan_order(ORDER, cell(name))


@pytest.mark.parametrize("name", ["compact", "default"])
def test_three_flavors_with_feed_forward_meet_the_goals(name: str) -> None:
    c = cell(name)
    res = simulate(plan(name), c, "ff")
    assert res.t.size == round(plan(name).cycle_time_s * 1000) + 1
    assert np.all(res.tracking_error_rad <= GOAL_TRACKING_RAD)
    assert res.tilt_max_deg <= GOAL_TILT_DEG
    assert res.saturated_steps == (0, 0, 0, 0) and not res.contacts
    assert res.verdict == "served"
    if c.cone_accel_max_mps2 is not None:  # the plan rides its bound: the twin stays near it
        assert abs(res.tcp_accel_max_mps2 / c.cone_accel_max_mps2 - 1) <= GOAL_ACCEL_RTOL
    # the simulated TCP follows conebot's FK of the plan (an independent path to the same place)
    from conebot import tcp_position

    err = np.linalg.norm(tcp_position(c.arm, res.q) - tcp_position(c.arm, res.q_ref), axis=-1)
    assert float(err.max()) < 1e-3


def test_servos_alone_lag_and_spill_on_the_compact_cell() -> None:
    ff = simulate(plan("compact"), cell("compact"), "ff")
    pd = simulate(plan("compact"), cell("compact"), "pd")
    assert np.max(pd.tracking_error_rad) > 5 * np.max(ff.tracking_error_rad)
    assert pd.tcp_accel_max_mps2 > 1.5 * 2.5 and pd.verdict == "spilled"


def _weak(arm: Arm) -> Arm:
    """Motors halfway between holding the arm and driving the planned accelerations."""
    from conebot.dynamics import torque_terms
    from conebot.dynamics.feasibility import payload_schedule

    dyn = arm.dynamics
    assert dyn is not None
    p = plan("compact")
    t = np.linspace(0, p.cycle_time_s, 20_001)
    q, qd, qdd, _ = p.evaluate(t)
    terms = torque_terms(arm, q, qd, qdd, payload_schedule(p, dyn.payload, t))
    static = np.max(np.abs(terms.static), axis=0)
    peak = np.max(np.abs(terms.inertial + terms.viscous + terms.static), axis=0)
    motors = tuple(
        replace(m, torque_max=float(lim))
        for m, lim in zip(dyn.motors, (static + peak) / 2, strict=True)
    )
    return replace(arm, dynamics=replace(dyn, motors=motors))


def test_an_unchecked_plan_on_weak_motors_saturates_and_a_checked_one_is_served() -> None:
    weak = replace(cell("compact"), arm=_weak(cell("compact").arm), max_cycle_s=120.0)
    forced = simulate(plan("compact"), weak, "ff")  # the plan made for stronger motors
    assert max(forced.saturated_steps) > 0 and forced.verdict != "served"
    assert np.max(forced.tracking_error_rad) > GOAL_TRACKING_RAD
    checked = plan_order(ORDER, weak)  # the planner slows the moves the motors cannot drive
    assert checked.cycle_time_s > plan("compact").cycle_time_s
    res = simulate(checked, weak, "ff")
    assert res.saturated_steps == (0, 0, 0, 0) and res.verdict == "served"


def test_mujoco_reports_a_contact_conebot_did_not_plan_for() -> None:
    """A box dropped onto the path after planning: MuJoCo's own collision check finds it."""
    c = cell("compact")
    p = plan("compact")
    q_mid = p.evaluate(p.segments[2].start_s + p.segments[2].duration_s / 2)[0]
    from conebot import tcp_position

    box = Box("crate", tcp_position(c.arm, q_mid), np.full(3, 0.02), np.eye(3))
    crowded = replace(c, geometry=replace(c.geometry, boxes=(*c.geometry.boxes, box)))
    res = simulate(p, crowded, "ff")
    assert res.verdict == "collided"
    assert any("crate" in (x.geom1, x.geom2) and x.min_distance_m < 0 for x in res.contacts)


def test_refuses_bad_arguments() -> None:
    with pytest.raises(InputError, match=r"control = 'bang' is invalid"):
        simulate(plan("compact"), cell("compact"), "bang")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"kp = -1\.0 is invalid"):
        simulate(plan("compact"), cell("compact"), kp=-1.0)
    with pytest.raises(InputError, match="has no inertial model"):
        simulate(
            plan("compact"),
            replace(cell("compact"), arm=replace(cell("compact").arm, dynamics=None)),
        )


def test_people_are_mocap_spheres_whose_contacts_are_collisions() -> None:
    from conebot.safety.obstacles import parse_sphere_spec

    c, p = cell("compact"), plan_order(["mango"], cell("compact"))
    far = parse_sphere_spec("3,-1,0.3:3,1,0.3:0.1:0:8", "passer-by")
    assert simulate(p, c, people=[far]).verdict == "served"
    across = parse_sphere_spec("0.3,-0.6,0.3:0.3,0.6,0.3:0.1:0:8", "walker")
    res = simulate(p, c, people=[across])
    assert res.verdict == "collided"
    hit = [x for x in res.contacts if "walker" in (x.geom1, x.geom2)]
    assert hit and all(0 <= x.start_s <= 8 for x in hit)  # only while the track runs
