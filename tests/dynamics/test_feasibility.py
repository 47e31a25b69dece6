"""Torque feasibility: the payload schedule, the check, the slow-down factor (closed form and
brute force), the planner's re-timing, the verifier's check and the holding check of cells."""

from __future__ import annotations

import functools
import math
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from conebot import ConfigError, InfeasibleError
from conebot.config import load_cell
from conebot.dynamics import inverse_dynamics
from conebot.dynamics.feasibility import (
    payload_schedule,
    slowed_plan,
    torque_check,
    torque_time_scale,
    torque_verdict,
)
from conebot.model.arm import Arm
from conebot.model.cell import Cell
from conebot.model.inertia import Motor
from conebot.planning import plan_order
from conebot.trajectory.move import plan_move
from conebot.trajectory.plan import Plan, Segment

ORDER = ("vanilla", "chocolate", "mango")


@functools.cache
def compact() -> Cell:
    return load_cell("compact")


@functools.cache
def plan3() -> Plan:
    return plan_order(ORDER, compact())


def _with_limits(arm: Arm, limits: list[float]) -> Arm:
    dyn = arm.dynamics
    assert dyn is not None
    motors = tuple(replace(m, torque_max=lim) for m, lim in zip(dyn.motors, limits, strict=True))
    return replace(arm, dynamics=replace(dyn, motors=motors))


def _tight(p: Plan, arm: Arm) -> Arm:
    """Limits halfway between the largest holding torque and the planned peak of each joint."""
    from conebot.dynamics import torque_terms

    dyn = arm.dynamics
    assert dyn is not None
    t = np.linspace(0, p.cycle_time_s, 20_001)
    q, qd, qdd, _ = p.evaluate(t)
    terms = torque_terms(arm, q, qd, qdd, payload_schedule(p, dyn.payload, t))
    static = np.max(np.abs(terms.static), axis=0)
    peak = np.max(np.abs(terms.inertial + terms.viscous + terms.static), axis=0)
    return _with_limits(arm, ((static + peak) / 2).tolist())


def test_the_payload_grows_as_the_order_is_served() -> None:
    p, dyn = plan3(), compact().arm.dynamics
    assert dyn is not None
    dwell = {s.target: s for s in p.segments if s.kind == "dwell"}
    pl = dyn.payload
    mid = {k: s.start_s + s.duration_s / 2 for k, s in dwell.items()}
    got = payload_schedule(
        p, pl, [0.0, mid["cone"], mid["vanilla"], mid["mango"], mid["customer"], p.cycle_time_s]
    )
    by_hand = [0.0, 0.02, 0.02 + 0.085 / 2, 0.02 + 2.5 * 0.085, 0.02 + 3 * 0.085, 0.0]
    np.testing.assert_allclose(got, by_hand, atol=1e-15)


def test_peaks_are_the_largest_torques_on_an_independent_fine_sampling() -> None:
    p, arm = plan3(), compact().arm
    report = torque_check(p, arm)
    assert report.ok and not report.violations
    t = np.linspace(0, p.cycle_time_s, 200_001)  # 0.1 ms, a different grid
    q, qd, qdd, _ = p.evaluate(t)
    dyn = arm.dynamics
    assert dyn is not None
    tau = inverse_dynamics(arm, q, qd, qdd, payload_schedule(p, dyn.payload, t))
    fine = np.max(np.abs(tau), axis=0) / dyn.torque_max
    # the fine grid never finds more than the check (breakpoints included) beyond sampling
    assert np.all(fine <= np.array(report.peak_ratio) * (1 + 1e-6))
    np.testing.assert_allclose(report.peak_ratio, fine, rtol=1e-4)  # the grid misses edges
    assert max(report.peak_ratio) < 1


def test_violations_name_joint_time_torque_and_limit() -> None:
    p = plan3()
    peak = torque_check(p, compact().arm).peak_torque_nm
    limits = [12.0, abs(peak[1]) * 0.9, 6.0, 2.0]
    report = torque_check(p, _with_limits(compact().arm, limits))
    assert not report.ok and {v.joint for v in report.violations} == {2}
    worst = max(report.violations, key=lambda v: abs(v.torque_nm))
    assert worst.torque_nm == pytest.approx(peak[1]) and worst.limit_nm == limits[1]
    assert worst.start_s <= worst.t_s <= worst.end_s
    ok, lines = torque_verdict(p, _with_limits(compact().arm, limits))
    assert not ok and lines[0].startswith("motor torque exceeded: joint 2 needs")


def _one_move_plan(arm: Arm, dq1: float) -> Plan:
    q0 = np.array([0.0, 0.3, 0.4, arm.gamma - 0.7])
    mv = plan_move(q0, q0 + [dq1, 0, 0, 0], arm.limits, "bang-bang")
    seg = Segment("move", 0.0, mv.duration, "home", "home", "spin", mv.q_from, mv.q_to, mv)
    return Plan((), "test", "bang-bang", (seg,), (("home", q0),), mv.duration, 0.0, ("joints",))


def test_slow_down_factor_has_the_closed_form_of_a_single_spinning_joint() -> None:
    """Joint 1 alone, frictionless, bang-bang: |τ1| = M11·a/k² ≤ L gives k = √(M11·a/L);
    M11 from pinocchio's CRBA on the exported URDF (an independent mass matrix)."""
    pin = pytest.importorskip("pinocchio")
    from tests.oracles import pin_from_urdf

    arm = compact().arm
    dyn = arm.dynamics
    assert dyn is not None
    frictionless = tuple(Motor(1e5, m.gear_ratio, m.rotor_inertia) for m in dyn.motors)
    arm = replace(arm, dynamics=replace(dyn, motors=frictionless))
    p = _one_move_plan(arm, 2.0)
    q0 = p.segments[0].q_from
    model = pin_from_urdf(arm, 0.0)
    M11 = pin.crba(model, model.createData(), q0)[0, 0]
    a = arm.limits.acceleration[0]
    L = 0.5 * M11 * a  # half what the planned move needs
    k = torque_time_scale(p, _with_limits(arm, [L, 1e5, 1e5, 1e5]))
    assert k == pytest.approx(math.sqrt(M11 * a / L), rel=1e-9)


def test_slow_down_factor_is_the_smallest_that_works() -> None:
    p, arm = plan3(), compact().arm
    tight = _tight(p, arm)
    dt = 5e-3  # coarser than the verifier's, to keep the brute force quick
    k = torque_time_scale(p, tight, dt)
    assert k > 1
    n = len(p.moves)
    assert torque_check(slowed_plan(p, [k * (1 + 1e-3)] * n), tight, dt).ok
    assert not torque_check(slowed_plan(p, [k * (1 - 1e-3)] * n), tight, dt).ok
    # brute force: bisection on k with the check of the slowed plans agrees
    lo, hi = 1.0, 4.0
    for _ in range(11):
        mid = (lo + hi) / 2
        ok = torque_check(slowed_plan(p, [mid] * n), tight, dt).ok
        lo, hi = (lo, mid) if ok else (mid, hi)
    assert hi == pytest.approx(k, rel=2e-3)


def test_the_planner_retimes_a_plan_the_motors_cannot_drive() -> None:
    p = plan3()
    tight = _tight(p, compact().arm)
    slow = plan_order(ORDER, replace(compact(), arm=tight, max_cycle_s=100.0))
    assert slow.verification is not None and slow.verification.ok
    assert slow.verification.checks["torque_ok"]
    assert slow.cycle_time_s > p.cycle_time_s
    assert torque_check(slow, tight).ok


def test_the_verifier_reports_torque_over_the_limit() -> None:
    from conebot.planning import verify_plan

    p = plan3()
    peak = torque_check(p, compact().arm).peak_torque_nm
    cell = replace(
        compact(), arm=_with_limits(compact().arm, [12.0, 12.0, abs(peak[2]) * 0.9, 2.0])
    )
    report = verify_plan(p, cell)
    assert not report.ok and not report.checks["torque_ok"]
    assert any(f.startswith("motor torque exceeded: joint 3 needs") for f in report.failures)
    assert report.peak_torque_ratio[2] == pytest.approx(1 / 0.9, rel=1e-12)  # joint 3 binds
    assert max(verify_plan(p, compact()).peak_torque_ratio) <= 1.0 + 1e-9
    bare = replace(compact(), arm=replace(compact().arm, dynamics=None))
    assert verify_plan(p, bare).peak_torque_ratio == ()


def test_the_verifiers_slowdowns_are_per_move_the_smallest_that_work() -> None:
    from conebot.planning import verify_plan

    p = plan3()
    cell = replace(compact(), arm=_tight(p, compact().arm), max_cycle_s=100.0)
    ks = verify_plan(p, cell).torque_slowdowns
    assert len(ks) == len(p.moves) and max(ks) > 1.0
    assert verify_plan(p, compact()).torque_slowdowns == (1.0,) * len(p.moves)
    moves = [i for i, s in enumerate(p.segments) if s.move is not None]
    for i, k in enumerate(ks):
        seg = p.segments[moves[i]]
        for f, ok in ((1 + 1e-3, True), (1 - 1e-3, False)):
            if k == 1.0 and not ok:
                continue
            scales = [1.0] * len(ks)
            scales[i] = max(k * f, 1.0)
            slow = slowed_plan(p, scales)
            s2 = slow.segments[moves[i]]
            inside = [
                v
                for v in torque_check(slow, cell.arm).violations
                if v.end_s >= s2.start_s and v.start_s <= s2.start_s + s2.duration_s
            ]
            assert (not inside) == ok, (i, k, f, seg.label, inside[:1])


def test_an_arm_that_cannot_hold_still_is_refused_at_any_speed() -> None:
    p = plan3()
    weak = _with_limits(compact().arm, [12.0, 1.0, 6.0, 2.0])
    with pytest.raises(
        InfeasibleError,
        match=r"joint 2 needs .* N·m to hold the arm .* over "
        r"its limit 1 N·m: no slow-down helps",
    ):
        torque_time_scale(p, weak)


def test_a_cell_whose_motors_cannot_hold_the_arm_is_rejected(tmp_path: Path) -> None:
    text = resources.files("conebot.data").joinpath("compact.toml").read_text("utf-8")
    path = tmp_path / "weak.toml"
    path.write_text(
        text.replace(
            "torque_max_nm = [12.0, 12.0, 6.0, 2.0]", "torque_max_nm = [12.0, 12.0, 1.0, 2.0]"
        )
    )
    with pytest.raises(
        ConfigError,
        match=r"weak\.toml: stations\.\w+: the motors cannot "
        r"hold the arm here: joint 3 needs \d\.\d+ N·m .* over its limit 1 N·m",
    ):
        load_cell(path)
