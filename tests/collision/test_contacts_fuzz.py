"""Seeded fuzz: the screened contact check against the frozen full one (tests/collision/frozen)
on hand-built and crowded plans, bit for bit.

Each case takes a shipped cell's plan and tampers with its timeline (a move left out or a
dwell moved elsewhere: q jumps; gaps between segments; no dwells; longer or shorter dwells),
adds random boxes at any orientation near a shape's path, sometimes tilts and shifts the floor
(so its pairs do change with joint 1), adds people (straight or multi-waypoint tracks, some
fast, some appearing for an instant) and asks for a random clearance with random relaxed
intervals. The plans keep every law's duration, so :meth:`Plan.evaluate` stays a function of
the time alone (a segment shorter than its law is another matter, see the report of issue 12's
review).

Distances are compared to 1e-15 m, everything else exactly: the capsule–box kernel's last bits
depend on which rows it is given together (case 31: one interval's minimum −0.06297225086667228
against the full check's −0.0629722508666723, 2 ulp), and the screen evaluates fewer rows.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conebot.collision import contacts as new
from conebot.collision.clearance import Clearance
from conebot.config import load_cell
from conebot.model.shapes import Box, MovingSphere, link_capsules
from conebot.planning import Cell, Plan, Segment, plan_order
from conebot.safety.obstacles import constant_velocity
from tests.collision.frozen import contacts as old

CASES = 16


Spans = list[tuple[float, float, str, str, float]]


def _fields(rep: new.ContactReport | old.ContactReport) -> tuple[bool, float, float, object, Spans]:
    spans = [(c.start_s, c.end_s, c.link, c.obstacle, c.min_distance_m) for c in rep.intervals]
    return (
        rep.collision_free,
        rep.min_distance_m,
        rep.min_distance_t_s,
        rep.min_distance_pair,
        spans,
    )


@pytest.fixture(scope="module")
def plans() -> list[tuple[Cell, Plan]]:
    out = []
    for name in ("default", "compact", "counter"):
        cell = load_cell(name)
        out += [(cell, plan_order(o, cell)) for o in (["mango"], ["vanilla", "chocolate", "mango"])]
    return out


def _lay(plan: Plan, segs: list[Segment], gaps: list[float] | None = None) -> Plan:
    t, out = 0.0, []
    for k, s in enumerate(segs):
        t += gaps[k] if gaps else 0.0
        out.append(dataclasses.replace(s, start_s=t))
        t += s.duration_s
    return dataclasses.replace(plan, segments=tuple(out), cycle_time_s=t)


def _tamper(rng: np.random.Generator, plan: Plan, mode: str) -> Plan:
    segs = list(plan.segments)
    if mode == "move left out":
        k = int(rng.choice([i for i, s in enumerate(segs) if s.kind == "move"]))
        return _lay(plan, segs[:k] + segs[k + 1 :])
    if mode == "dwell elsewhere":
        k = int(rng.choice([i for i, s in enumerate(segs) if s.kind == "dwell"]))
        q = segs[k].q_from + rng.normal(0, rng.choice([1e-6, 0.01, 0.3]), 4)
        segs[k] = dataclasses.replace(segs[k], q_from=q, q_to=q)
        return _lay(plan, segs)
    if mode == "gaps":
        return _lay(plan, segs, [float(rng.choice([0.0, rng.uniform(0, 0.3)])) for _ in segs])
    if mode == "no dwells":
        return _lay(plan, [s for s in segs if s.kind == "move"])
    f = rng.uniform(0.0, 2.0)  # dwells scaled
    return _lay(
        plan,
        [
            dataclasses.replace(s, duration_s=s.duration_s * f) if s.kind == "dwell" else s
            for s in segs
        ],
    )


def _box(rng: np.random.Generator, cell: Cell, plan: Plan, k: int) -> Box:
    t = rng.uniform(0.0, plan.cycle_time_s)
    segs, cone = link_capsules(cell.arm, plan.evaluate(np.array([t]))[0])
    i = int(rng.integers(0, 5))
    at = cone[0] if i == 4 else segs[0, i].mean(0)
    a, b = rng.uniform(0, np.pi, 2)
    rz = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(b), -np.sin(b)], [0.0, np.sin(b), np.cos(b)]])
    return Box(
        f"rand{k}",
        at + rng.normal(0, rng.choice([0.03, 0.1, 0.3]), 3),
        rng.uniform(0.005, 0.15, 3),
        rz @ rx if rng.random() < 0.5 else rz,
    )


def _person(rng: np.random.Generator, cell: Cell, plan: Plan, k: int) -> MovingSphere:
    T, fast = plan.cycle_time_s, 15.0 if rng.random() < 0.2 else 2.0
    t0 = rng.uniform(-1.0, T)
    if rng.random() < 0.3:  # a recorded track: a few waypoints (one: there for an instant)
        ts = t0 + np.cumsum(rng.uniform(0.003, 1.0, int(rng.integers(1, 6))))
        pts = link_capsules(cell.arm, plan.evaluate(np.clip(ts, 0, T))[0])[1]
        pts = pts + rng.normal(0, 0.1, pts.shape)
        if len(ts) > 1:  # slowed to the speed wanted
            steps = np.diff(pts, axis=0)
            v = np.linalg.norm(steps, axis=1).max() / np.diff(ts).min()
            pts = pts[0] + np.vstack([np.zeros(3), np.cumsum(steps, 0)]) * min(1.0, fast / v)
        return MovingSphere(f"p{k}", float(rng.uniform(0.0, 0.2)), ts, pts)
    t1 = t0 + float(rng.choice([0.005, 0.05, 0.5, 3.0]))
    tcp = link_capsules(cell.arm, plan.evaluate(np.clip([t0, t1], 0.0, T))[0])[1]
    p0 = tcp[0] + rng.normal(0, 0.15, 3)
    p1 = p0 if rng.random() < 0.2 else tcp[1] + rng.normal(0, 0.15, 3)
    p1 = p0 + (p1 - p0) * min(1.0, 0.99 * fast * (t1 - t0) / max(np.linalg.norm(p1 - p0), 1e-12))
    return constant_velocity(f"p{k}", p0, p1, float(rng.uniform(0.0, 0.2)), t0, t1)


@pytest.mark.parametrize("seed", range(CASES))
def test_tampered_crowded_plans_report_the_same(plans: list[tuple[Cell, Plan]], seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    cell, plan = plans[seed % len(plans)]
    modes = ("move left out", "dwell elsewhere", "gaps", "no dwells", "dwells scaled")
    plan = _tamper(rng, plan, modes[seed % len(modes)])
    g = cell.geometry
    g = dataclasses.replace(g, boxes=(*g.boxes, *(_box(rng, cell, plan, k) for k in range(3))))
    if g.floor is not None and rng.random() < 0.4:
        n = np.array([*rng.normal(0, 0.2, 2), 1.0]) if rng.random() < 0.5 else np.eye(3)[2]
        shift = float(rng.normal(0, 0.1))
        floor = dataclasses.replace(
            g.floor, normal=n / np.linalg.norm(n), offset=g.floor.offset + shift
        )
        g = dataclasses.replace(g, floor=floor)
    cell = dataclasses.replace(cell, geometry=g)
    people = [_person(rng, cell, plan, k) for k in range(int(rng.integers(0, 3)))]
    fixtures = [b.name for b in g.boxes] + ["floor"]
    starts = rng.uniform(-1.0, plan.cycle_time_s, int(rng.integers(0, 4)))
    need = float(rng.choice([0.0, 0.01, 0.03, 0.1, rng.uniform(0.0, 0.3)]))
    relaxed = tuple(
        (
            float(t0),
            float(t0 + rng.uniform(0.001, 4.0)),
            str(rng.choice(fixtures)),
            float(rng.choice([0.0, rng.uniform(0.0, need)])),
        )
        for t0 in starts
    )  # (an allowance is at most the need)
    for clearance in (None, (need, relaxed)):
        a = new.check_collisions(
            plan, cell, people, None if clearance is None else Clearance(*clearance)
        )
        b = old.check_collisions(
            plan, cell, people, None if clearance is None else old.Clearance(*clearance)
        )
        fa, fb = _fields(a), _fields(b)
        assert (fa[0], fa[2], fa[3]) == (fb[0], fb[2], fb[3])
        assert fa[1] == pytest.approx(fb[1], rel=0, abs=1e-15)
        assert [x[:4] for x in fa[4]] == [x[:4] for x in fb[4]]
        assert [x[4] for x in fa[4]] == pytest.approx([x[4] for x in fb[4]], rel=0, abs=1e-15)
        assert a.evaluations <= b.evaluations
