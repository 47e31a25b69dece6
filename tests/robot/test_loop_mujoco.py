"""The closed loop on the MuJoCo twin: whole orders served with the servo's real tracking
error, a stalled joint 2 stopped in the first cycle past the tolerance, the arm then held."""

from __future__ import annotations

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.planning import plan_order
from conebot.robot import ManualClock
from conebot.robot.loop import ControlLoop
from conebot.sim import simulate

pytest.importorskip("mujoco")
from conebot.robot.mujoco import MujocoDriver

ORDER = ("vanilla", "chocolate", "mango")


@pytest.mark.parametrize("name", ["compact", "counter"])
def test_a_three_flavor_order_is_served_closed_loop(name: str) -> None:
    cell = load_cell(name)
    plan = plan_order(cell.menu[:3], cell)
    clock = ManualClock()
    with MujocoDriver(cell, clock=clock, ticks_per_rev=0) as arm:
        r = ControlLoop(arm, cell, clock).run(plan)
    assert r.outcome == "done" and r.faults == ()
    # the servo's own error, against the offline replay of the same plan with the same servo
    # (1 ms reference there, 100 Hz set points here): the same order of magnitude, far inside
    # the cell's tolerance
    replay = simulate(plan, cell).tracking_error_rad
    assert np.all(r.tracking_error_max > 0)
    assert np.all(r.tracking_error_max <= np.maximum(3 * replay, np.radians(0.05)))
    assert np.all(r.tracking_error_max < np.array(cell.driver.tracking_tolerance) / 10)
    home = plan.arrivals[-1][1]
    assert np.max(np.abs(r.state.q - home)) < np.radians(0.05)  # measured: it is home


def test_a_stalled_joint_2_is_a_protective_stop_in_the_first_cycle_past_the_tolerance() -> None:
    cell = load_cell("compact")
    plan = plan_order(ORDER, cell)
    clock = ManualClock()
    stall_at = 300  # cycles: during the move to vanilla
    tol = cell.driver.tracking_tolerance[1]
    with MujocoDriver(cell, clock=clock, ticks_per_rev=0) as arm:
        n = [0]

        def command() -> None:
            n[0] += 1
            if n[0] == stall_at:
                arm.inject("stalled", joint=2)

        r = ControlLoop(arm, cell, clock, command=command).run(plan)  # type: ignore[arg-type]
        # the jammed servo saturates (the twin reports it) before or as the error passes the
        # tolerance: either way the stop names joint 2 and comes no later than the first
        # cycle past the tolerance
        assert r.outcome in ("tracking", "fault") and r.faults[0].joint == 2, r.reason
        assert r.faults[0].kind in ("tracking", "saturated")
        err = np.abs(r.trace_q[1:, 1] - r.trace_cmd[: len(r.trace_q) - 1, 1])
        assert np.all(err[:-1] <= tol)  # never a cycle past the tolerance before the stop
        assert err[: stall_at - 2].max() < tol / 10  # it tracked well until the stall
        assert arm.torque_on  # held
        held = arm.read().q
        clock.advance(1.0)
        after = arm.read()
        assert np.max(np.abs(after.q - held)) < np.radians(0.5) and np.max(np.abs(after.qd)) < 0.05
