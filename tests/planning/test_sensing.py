"""The people sensor's range against the plan (issue 27): the need, the check, the slow-down.

Independent of the planner: the need is held to the monitor's own rate rule (its compiled
kernel), the capped moves to TOPP-RA on a velocity constraint and to the trapezoid's closed
form, and the guarantee to a dense re-check (own point–segment geometry, 1 ms) of people who
appear at the sensor's edge or in an entry zone at random times.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.errors import InfeasibleError
from conebot.model.cell import Cell, EntryZone
from conebot.model.kinematics import joint_origins
from conebot.planning.planner import plan_order
from conebot.planning.protective import _rate, params_vector, sensing_need
from conebot.planning.sensing import speed_and_braking
from conebot.planning.verify import verify_plan
from conebot.safety.obstacles import MovingSphere
from conebot.safety.ssm import _move_params, monitor_plan
from conebot.trajectory.move import path_bounds

ORDER = ["vanilla", "chocolate", "mango"]


def _with_range(cell: Cell, R: float, zones: tuple[EntryZone, ...] = ()) -> Cell:
    return dataclasses.replace(
        cell, ssm=dataclasses.replace(cell.ssm, sensing_range_m=R, entry_zones=zones)
    )


@pytest.mark.parametrize("vb, beta", [(0.0, math.inf), (2.9, 0.27), (3.0, 5.5), (0.4, 40.0)])
def test_the_need_is_where_the_monitors_rule_first_keeps_full_rate(vb: float, beta: float) -> None:
    """A person seen at the need less one frame's approach gets rate 1 from the monitor's own
    kernel; a micrometre nearer, less than 1."""
    p = load_cell("default").ssm
    v = max(p.human_speed_mps, p.human_speed_near_mps)
    at = sensing_need(p, vb, beta) - (v + vb) * p.sensor_period_s
    P = params_vector(p)
    assert _rate(P, at + 1e-9, vb, beta, v) == 1.0
    if math.isfinite(beta):
        assert _rate(P, at - 1e-6, vb, beta, v) < 1.0


def test_the_shipped_cells_state_a_range_their_plans_fit() -> None:
    for name, R in (("default", 13.5), ("compact", 3.0), ("counter", 3.0)):
        cell = load_cell(name)
        assert cell.ssm.sensing_range_m == R
        report = plan_order(ORDER, cell).verification
        assert report is not None and report.checks["sensing_range_ok"]
        assert 0 < report.max_protective_m < report.sensing_need_m <= R


def test_the_verifier_fails_a_plan_too_fast_for_its_sensor() -> None:
    cell = load_cell("default")
    plan = plan_order(ORDER, cell)  # needs 13.4 m
    report = verify_plan(plan, _with_range(cell, 4.0))
    assert not report.ok and not report.checks["sensing_range_ok"]
    assert any("people sensor must see" in f and "gives 4 m" in f for f in report.failures)


def test_a_short_range_slows_the_plan_and_never_speeds_it() -> None:
    base = load_cell("default")
    cell = _with_range(base, 4.0)
    free, slow = plan_order(ORDER, base), plan_order(ORDER, cell)
    assert slow.verification is not None and slow.verification.ok
    assert slow.cycle_time_s > free.cycle_time_s
    assert slow.cycle_time_s - free.cycle_time_s == pytest.approx(slow.sensing_slowdown_s, abs=1e-9)
    for a, b in zip(free.moves, slow.moves, strict=True):
        assert b.duration_s >= a.duration_s - 1e-12
        vb, beta = speed_and_braking(cell, b.move)
        assert sensing_need(cell.ssm, vb, beta) <= 4.0 * (1 + 1e-9)
    assert slow.verification.sensing_need_m == pytest.approx(4.0, rel=1e-6)  # the cap binds


def test_capped_moves_are_time_optimal_for_the_speed_bound() -> None:
    """On the paper's cell (bang-bang law, no cone bound) the speed cap is the only other
    bound: every capped move is TOPP-RA's minimum time under |ṡ| ≤ cap, |s̈| ≤ a_s (and the
    trapezoid's closed form 1/cap + cap/a_s)."""
    toppra = pytest.importorskip("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    cell = _with_range(load_cell("default"), 4.0)
    free = plan_order(ORDER, load_cell("default"))
    plan = plan_order(ORDER, cell)
    checked = 0
    for a, b in zip(free.moves, plan.moves, strict=True):
        if b.duration_s <= a.duration_s + 1e-9:
            continue  # not capped
        cap = b.move.profile.peak_speed()
        a_s = path_bounds(b.move.delta, cell.arm.limits)[1]
        path = toppra.SplineInterpolator([0.0, 1.0], [[0.0], [1.0]])
        cons = [
            constraint.JointVelocityConstraint(np.array([[-cap, cap]])),
            constraint.JointAccelerationConstraint(np.array([[-a_s, a_s]])),
        ]
        traj = algo.TOPPRA(cons, path, gridpoints=np.linspace(0, 1, 2001)).compute_trajectory(0, 0)
        assert b.duration_s == pytest.approx(traj.duration, rel=2e-3)
        assert b.duration_s == pytest.approx(1 / cap + cap / a_s, rel=1e-9)
        checked += 1
    assert checked >= 3


def test_no_speed_fits_a_range_below_the_static_terms() -> None:
    with pytest.raises(InfeasibleError, match=r"at least 0\.347 m .* gives 0\.3 m"):
        plan_order(ORDER, _with_range(load_cell("default"), 0.3))


def _arm_distance(cell: Cell, q: np.ndarray, centers: np.ndarray, radius: float) -> np.ndarray:
    """Own geometry: the smallest point–segment distance of the links and the cone sphere
    (numpy, written here) to a sphere, per row of q (N, 4) and centers (N, 3)."""
    o = joint_origins(cell.arm, q)  # (N, 5, 3)
    g = cell.geometry
    best = np.full(len(q), np.inf)
    for i in range(4):
        a, b = o[:, i], o[:, i + 1]
        ab = b - a
        t = np.clip(
            np.einsum("ij,ij->i", centers - a, ab)
            / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300),
            0.0,
            1.0,
        )
        d = np.linalg.norm(centers - (a + t[:, None] * ab), axis=1) - g.link_radius[i]
        best = np.minimum(best, d)
    return np.minimum(best, np.linalg.norm(centers - o[:, 4], axis=1) - g.cone_radius) - radius


def _walker(
    cell: Cell,
    plan,
    rng: np.random.Generator,
    R: float,
    zone: EntryZone | None,
    radius: float = 0.15,
) -> MovingSphere:  # type: ignore[no-untyped-def]
    """A person who appears at a random time at the sensor's edge (separation R from the arm
    as it is then: alone, the arm is on its plan until it sees them) or inside ``zone``, and
    walks at v_fast straight at the arm's base."""
    v = max(cell.ssm.human_speed_mps, cell.ssm.human_speed_near_mps)
    t0 = float(rng.uniform(0.0, plan.cycle_time_s))
    q0 = plan.evaluate(np.array([t0]))[0]
    if zone is None:
        a = rng.uniform(-2.6, 2.6)
        u = np.array([math.cos(a), math.sin(a), 0.0])
        c = np.array([0.0, 0.0, float(rng.uniform(0.2, 0.6))])
        lo, hi = 0.0, R + 3.0
        for _ in range(60):  # the point on the ray from the base axis at separation R
            mid = 0.5 * (lo + hi)
            d = _arm_distance(cell, q0, (c + mid * u)[None], radius)[0]
            lo, hi = (mid, hi) if d < R else (lo, mid)
        start = c + hi * u
    else:
        half = np.array(zone.size) / 2 - radius
        start = np.array(zone.center) + rng.uniform(-1, 1, 3) * half
    goal = np.array([0.0, 0.0, start[2]])
    T = float(np.linalg.norm(goal - start)) / v
    return MovingSphere("walker", radius, np.array([t0, t0 + T]), np.array([start, goal]))


def _worst(cell: Cell, plan, walker: MovingSphere, R: float) -> tuple[float, int]:  # type: ignore[no-untyped-def]
    """Dense re-check at 1 ms: min of separation − S_p while the arm moves, and the moving
    instants in contact."""
    p = cell.ssm
    safe = monitor_plan(plan, cell, [walker], p, seen_within_m=R)
    t = np.arange(safe.t[0], safe.t[-1], 1e-3)
    q, sigma = safe.configuration_at(t)
    qd = plan.evaluate(sigma)[1]
    rate = np.interp(t, safe.t, safe.rate)
    on = walker.active(t)
    d = np.full(len(t), np.inf)
    d[on] = _arm_distance(cell, q[on], walker.position(t[on]), walker.radius)
    starts, vb, beta = _move_params(plan, cell, p)
    k = np.clip(np.searchsorted(starts, sigma, side="right") - 1, 0, len(starts) - 1)
    moving = (rate > 0) & (np.max(np.abs(qd), axis=1) > 0) & on
    v = max(p.human_speed_mps, p.human_speed_near_mps, walker.max_speed)
    ts = np.where(np.isfinite(beta[k]), rate / beta[k], 0.0)
    vr = rate * vb[k]
    sp = (
        v * (p.reaction_time_s + ts)
        + vr * p.reaction_time_s
        + vr * ts / 2
        + p.intrusion_m
        + p.sensor_uncertainty_m
        + p.robot_uncertainty_m
    )
    margin = d - sp
    return float(np.min(margin[moving], initial=np.inf)), int(np.sum((d < 0) & moving))


CASES = [("default", 13.5), ("default", 4.0), ("compact", 3.0), ("compact", 1.45), ("counter", 3.0)]


@pytest.mark.parametrize("name, R", CASES)
def test_people_first_seen_at_the_sensors_edge_stay_outside_s_p(name: str, R: float) -> None:
    cell = _with_range(load_cell(name), R)
    plan = plan_order(ORDER, cell)
    rng = np.random.default_rng(27)
    for _ in range(6):
        worst, contacts = _worst(cell, plan, _walker(cell, plan, rng, R, None), R)
        assert worst >= -1e-3 and contacts == 0, (name, R, worst, contacts)


def test_people_appearing_in_an_entry_zone_stay_outside_s_p() -> None:
    door = EntryZone("door", (1.4, 0.9, 0.9), (0.5, 0.5, 1.8))
    cell = _with_range(load_cell("compact"), 3.0, (door,))
    plan = plan_order(ORDER, cell)
    assert plan.verification is not None and plan.verification.ok
    rng = np.random.default_rng(5)
    for _ in range(6):
        worst, contacts = _worst(cell, plan, _walker(cell, plan, rng, 3.0, door), 3.0)
        assert worst >= -1e-3 and contacts == 0, (worst, contacts)


def test_the_recheck_catches_a_plan_too_fast_for_its_sensor() -> None:
    """The control: the paper's plan at full speed with a 4 m sensor lets people seen at the
    edge inside S_p (the re-check above can fail)."""
    free = load_cell("default")
    plan = plan_order(ORDER, free)
    cell = _with_range(free, 4.0)
    rng = np.random.default_rng(27)
    worst = min(_worst(cell, plan, _walker(cell, plan, rng, 4.0, None), 4.0)[0] for _ in range(4))
    assert worst < -1.0
