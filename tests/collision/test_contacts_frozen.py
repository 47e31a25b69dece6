"""The screened contact check reports exactly what the check before issue 12's work did (kept
under tests/collision/frozen, verbatim from d576d19): the same collision-free verdict, intervals
(start, end, pair, depth), minimum distance, its time and pair, bit for bit, for less work.

Plans: the shipped cells' 3-flavor orders, at the cell's clearance, tighter ones (so that there
are intervals and bisection) and station allowances; the same plans against seeded random boxes
in their way and seeded random moving spheres (people: they appear and vanish mid-plan, cross
links fast, stand still).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conebot.collision import contacts as new
from conebot.collision.clearance import Clearance
from conebot.collision.pairs import SHAPES, make_pairs, pair_distances
from conebot.collision.speeds import shape_speed_bounds
from conebot.config import load_cell
from conebot.model.shapes import Box, MovingSphere, link_capsules
from conebot.planning import Cell, Plan, plan_order
from conebot.safety.obstacles import constant_velocity
from tests.collision.frozen import contacts as old

ORDER = ["vanilla", "chocolate", "mango"]


@pytest.fixture(scope="module")
def plans() -> dict[str, tuple[Cell, Plan]]:
    out = {}
    for name in ("default", "compact", "counter"):
        cell = load_cell(name)
        out[name] = (cell, plan_order(ORDER, cell))
    return out


def _fields(rep: new.ContactReport | old.ContactReport) -> tuple[object, ...]:
    return (
        rep.collision_free,
        rep.min_distance_m,
        rep.min_distance_t_s,
        rep.min_distance_pair,
        [(c.start_s, c.end_s, c.link, c.obstacle, c.min_distance_m) for c in rep.intervals],
        None if rep.first_contact is None else rep.first_contact.start_s,
    )


Need = tuple[float, tuple[tuple[float, float, str, float], ...]]


def _same(plan: Plan, cell: Cell, spheres: list[MovingSphere], clearance: Need | None) -> int:
    """Assert the two reports agree bit for bit; returns the number of intervals."""
    c_new = None if clearance is None else Clearance(*clearance)
    c_old = None if clearance is None else old.Clearance(*clearance)
    a = new.check_collisions(plan, cell, spheres, c_new)
    b = old.check_collisions(plan, cell, spheres, c_old)
    assert _fields(a) == _fields(b)
    assert a.evaluations <= b.evaluations
    return len(a.intervals)


@pytest.mark.parametrize("name", ["default", "compact", "counter"])
def test_the_shipped_plans_report_the_same(plans: dict[str, tuple[Cell, Plan]], name: str) -> None:
    cell, plan = plans[name]
    fixtures = [b.name for b in cell.geometry.boxes] + ["floor"]
    relaxed = tuple((4.0, 9.0, f, 0.0) for f in fixtures) + ((12.0, 15.0, "floor", 0.02),)
    found = 0
    tight = 1.0 if name == "default" else 0.1  # the default cell keeps 0.65 m from all
    for clearance in (None, (cell.clearance_m, ()), (0.03, ()), (tight, ()), (0.05, relaxed)):
        found += _same(plan, cell, [], clearance)
    assert found > 0  # the tighter clearances are violated somewhere: intervals compared too
    # a clearance just under the fixtures' closest approach (whose certificate needs the
    # bisection there) while a self pair is closer still: the screen's certification
    # margin, not its minimum test, must keep those grid intervals
    everywhere = old.check_collisions(plan, cell, [], old.Clearance(10.0))
    assert _same(plan, cell, [], (10.0, ())) >= len(everywhere.intervals) > 0
    closest = min(c.min_distance_m for c in everywhere.intervals if c.obstacle not in SHAPES)
    _same(plan, cell, [], (closest - 0.004, ()))


def _random_box(rng: np.random.Generator, cell: Cell, plan: Plan, k: int) -> Box:
    """A box around a point the TCP passes through, often in the arm's way."""
    t = rng.uniform(0.0, plan.cycle_time_s)
    tcp = link_capsules(cell.arm, plan.evaluate(np.array([t]))[0])[1][0]
    a = rng.uniform(0, np.pi)
    rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return Box(f"rand{k}", tcp + rng.normal(0, 0.08, 3), rng.uniform(0.01, 0.08, 3), rot)


def _random_sphere(rng: np.random.Generator, cell: Cell, plan: Plan, k: int) -> MovingSphere:
    t0 = rng.uniform(-1.0, plan.cycle_time_s)
    t1 = t0 + rng.choice([0.05, 0.5, 3.0])
    at = np.clip([t0, t1], 0.0, plan.cycle_time_s)
    tcp = link_capsules(cell.arm, plan.evaluate(at)[0])[1]
    p0 = tcp[0] + rng.normal(0, 0.15, 3)
    p1 = p0 if rng.random() < 0.2 else tcp[1] + rng.normal(0, 0.15, 3)  # some stand still
    return constant_velocity(f"person{k}", p0, p1, float(rng.uniform(0.02, 0.15)), t0, t1)


@pytest.mark.parametrize("seed", range(4))
def test_random_boxes_and_people_report_the_same(
    plans: dict[str, tuple[Cell, Plan]], seed: int
) -> None:
    rng = np.random.default_rng(seed)
    name = ("default", "compact", "counter")[seed % 3]
    cell, plan = plans[name]
    boxes = [_random_box(rng, cell, plan, k) for k in range(int(rng.integers(1, 4)))]
    crowded = dataclasses.replace(
        cell, geometry=dataclasses.replace(cell.geometry, boxes=(*cell.geometry.boxes, *boxes))
    )
    spheres = [_random_sphere(rng, cell, plan, k) for k in range(int(rng.integers(1, 4)))]
    # a person standing well clear of a point the cone passes mid-move: the minimum then lies
    # between the screen's first samples, and only an exact screen finds the same one
    t_mid = rng.uniform(0.0, plan.cycle_time_s, 3)
    tcp = link_capsules(cell.arm, plan.evaluate(t_mid)[0])[1]
    away = rng.normal(0, 1, (3, 3))
    away *= rng.uniform(0.3, 0.6, (3, 1)) / np.linalg.norm(away, axis=1, keepdims=True)
    standing = [
        MovingSphere(f"still{k}", 0.1, np.array([-1.0, plan.cycle_time_s + 1]), np.array([p, p]))
        for k, p in enumerate(tcp + away)
    ]
    for person in standing:
        _same(plan, cell, [person], None)
    found = _same(plan, crowded, [], (cell.clearance_m, ()))
    found += _same(plan, cell, spheres, None)
    found += _same(plan, crowded, spheres[:1], (float(rng.uniform(0.0, 0.05)), ()))
    assert found > 0  # boxes and people in the way: contacts are compared, not only minima


def test_each_shape_moves_no_faster_than_its_bound(plans: dict[str, tuple[Cell, Plan]]) -> None:
    """The screen's per-shape bound, against finite differences of points on every shape
    (both axis ends, the middle, and the surface point furthest out) along every move."""
    for cell, plan in plans.values():
        bound = shape_speed_bounds(cell, plan)
        radius = np.array([*cell.geometry.link_radius, cell.geometry.cone_radius])
        for k, seg in enumerate(plan.segments):
            if seg.move is None:
                assert not bound[k].any()
                continue
            t = np.linspace(seg.start_s, seg.start_s + seg.duration_s, 2001)
            segs, cone = link_capsules(cell.arm, plan.evaluate(t)[0])
            pts = [
                np.stack([segs[:, i, 0], 0.5 * segs[:, i].sum(1), segs[:, i, 1]], 1)
                for i in range(4)
            ] + [cone[:, None]]
            for i, p in enumerate(pts):
                v = np.linalg.norm(np.diff(p, axis=0), axis=-1) / np.diff(t)[:, None]
                # a surface point adds at most ω·r; ω ≤ Σ|q̇| (joint 1 and the planar chain)
                omega = np.abs(seg.move.delta).sum() * seg.move.profile.peak_speed()
                if i:  # the base column (i = 0) moves only in itself: checked below
                    assert v.max() + omega * radius[i] <= bound[k, i] + 1e-9
        assert not bound[:, 0].any()  # the base column only turns about its own axis


def test_base_column_and_level_floor_pairs_do_not_change_with_joint_1(
    plans: dict[str, tuple[Cell, Plan]],
) -> None:
    """Why the screen's bound leaves joint 1 out for them: turning the base maps the column
    (link 1, on the joint-1 axis) and a level floor onto themselves."""
    rng = np.random.default_rng(7)
    for cell, _ in plans.values():
        pairs = [p for p in make_pairs(cell, []) if p.obstacle in ("link1", "floor")]
        assert {p.kind for p in pairs} == {"self", "floor"}
        q = rng.uniform(-np.pi, np.pi, (500, 4))
        turned = q + np.array([1.0, 0.0, 0.0, 0.0]) * rng.uniform(-np.pi, np.pi, (500, 1))
        t = np.zeros(500)
        d, d_turned = (pair_distances(cell, pairs, [], t, x) for x in (q, turned))
        np.testing.assert_allclose(d_turned, d, rtol=0, atol=1e-12)
        others = [p for p in make_pairs(cell, []) if p.kind == "box"]
        if others:  # a box does not turn with the base: those pairs do change
            b, b_turned = (pair_distances(cell, others, [], t, x) for x in (q, turned))
            assert np.abs(b_turned - b).max() > 0.01


def _move_left_out(plan: Plan, k: int) -> Plan:
    """The plan without move k, the timeline laid back to back: q jumps from the station
    before move k to the one after it (a hand-built plan the verifier rejects, but still
    checked, and reported; every segment keeps its law's duration, so the plan's law pieces
    stay in time order)."""
    t, segs = 0.0, []
    for i, s in enumerate(plan.segments):
        if i != k:
            segs.append(dataclasses.replace(s, start_s=t))
            t += s.duration_s
    return dataclasses.replace(plan, segments=tuple(segs), cycle_time_s=t)


def test_a_jump_in_q_inside_a_bracket_reports_the_same() -> None:
    """Where q jumps (a move left out), d(t) is only bounded from one side of the jump: a
    bracket around it must not be skipped on the two-sided bound. Found by fuzzing: the
    screen skipped the mango dwell after the jump, reporting the minimum 0.0802 m at 6.598 s
    instead of 0.08 m at the dwell's start, and a box the cone touches through the whole
    dwell from 6.598 s on instead of from the jump (4 s of contact missed)."""
    cell = load_cell("compact")
    plan = _move_left_out(plan_order(["mango"], cell), 2)
    _same(plan, cell, [], None)
    t_end = plan.segments[3].start_s  # the mango dwell's end, where the next move leaves
    tcp = link_capsules(cell.arm, plan.evaluate(np.array([t_end, t_end + 0.1]))[0])[1]
    away = (tcp[0] - tcp[1]) / np.linalg.norm(tcp[0] - tcp[1])
    box = Box(
        "blob", tcp[0] + away * (cell.geometry.cone_radius + 0.0095), np.full(3, 0.01), np.eye(3)
    )
    touched = dataclasses.replace(
        cell, geometry=dataclasses.replace(cell.geometry, boxes=(*cell.geometry.boxes, box))
    )
    assert _same(plan, touched, [], None) > 0
    blob = [c for c in new.check_collisions(plan, touched).intervals if c.obstacle == "blob"]
    assert blob[0].start_s == pytest.approx(plan.segments[2].start_s)  # from the jump on
