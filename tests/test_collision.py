"""Exact distances against coal; the continuous check; the paper's demo; SSM scenarios."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import hand_over_station
from scipy.spatial.transform import Rotation

from conebot import InputError
from conebot.cell import Cell, SsmParams, default_cell, load_cell
from conebot.collision import Box, capsule_box, capsule_capsule, capsule_sphere, sphere_box
from conebot.contacts import check_plan_collisions, make_pairs, pair_distances, robot_shapes
from conebot.obstacles import MovingSphere, constant_velocity, load_track_csv, parse_sphere_spec
from conebot.paper import paper_collision_demo
from conebot.planner import plan_order
from conebot.ssm import monitor_plan, protective_distance

coal = pytest.importorskip("coal")


def _coal(g1, T1, g2, T2) -> float:  # type: ignore[no-untyped-def]
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    return float(coal.distance(g1, T1, g2, T2, req, coal.DistanceResult()))


def _capsule(a: np.ndarray, b: np.ndarray, r: float):  # type: ignore[no-untyped-def]
    z = b - a
    L = float(np.linalg.norm(z))
    z = z / L
    x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    T = coal.Transform3s()
    T.setRotation(np.column_stack([x, np.cross(z, x), z]))
    T.setTranslation((a + b) / 2)
    return coal.Capsule(r, L), T


def _at(p: np.ndarray, R: np.ndarray | None = None):  # type: ignore[no-untyped-def]
    T = coal.Transform3s()
    T.setTranslation(p)
    if R is not None:
        T.setRotation(R)
    return T


def test_distances_agree_with_coal_on_1e5_random_cases(rng: np.random.Generator) -> None:
    """25 000 each of capsule–sphere, capsule–capsule, capsule–box, sphere–box; about a third
    penetrating; no sign disagreement anywhere (no false positive or negative)."""
    cell = default_cell()
    n = 25_000
    q = rng.uniform(-math.pi, math.pi, (n, 4))
    seg, _ = robot_shapes(cell, q)
    link = rng.integers(0, 4, n)
    a, b = seg[np.arange(n), link, 0], seg[np.arange(n), link, 1]
    r = rng.uniform(0.02, 0.3, n)
    c = a + rng.normal(0, 0.6, (n, 3))
    rs = rng.uniform(0.01, 0.5, n)
    a2, b2 = c, c + rng.normal(0, 0.5, (n, 3))
    r2 = rng.uniform(0.01, 0.3, n)
    ours = {
        "cs": capsule_sphere(a, b, r, c, rs).distance,
        "cc": capsule_capsule(a, b, r, a2, b2, r2).distance,
    }
    n_box = 100  # 100 random boxes, each against n / 100 capsules and spheres (vectorised)
    boxes = []
    for _ in range(n_box):
        R = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
        boxes.append(Box("b", rng.normal(0, 1.0, 3), rng.uniform(0.05, 0.6, 3), R))
    which = np.arange(n) % n_box
    ours["cb"] = np.empty(n)
    ours["sb"] = np.empty(n)
    for k, box in enumerate(boxes):
        sel = which == k
        # bring the box near its capsules so that about half the cases touch
        box = Box("b", a[sel].mean(axis=0) + rng.normal(0, 0.3, 3), box.half, box.rotation)
        boxes[k] = box
        ours["cb"][sel] = capsule_box(a[sel], b[sel], r[sel], box).distance
        ours["sb"][sel] = sphere_box(c[sel], rs[sel], box).distance
    ref = {key: np.empty(n) for key in ours}
    for k in range(n):
        cap, Tc = _capsule(a[k], b[k], r[k])
        ref["cs"][k] = _coal(cap, Tc, coal.Sphere(rs[k]), _at(c[k]))
        cap2, Tc2 = _capsule(a2[k], b2[k], r2[k])
        ref["cc"][k] = _coal(cap, Tc, cap2, Tc2)
        box = boxes[which[k]]
        bx = coal.Box(*(2 * box.half))
        Tb = _at(box.center, box.rotation)
        ref["cb"][k] = _coal(cap, Tc, bx, Tb)
        ref["sb"][k] = _coal(coal.Sphere(rs[k]), _at(c[k]), bx, Tb)
    for key in ours:
        np.testing.assert_allclose(ours[key], ref[key], atol=1e-9, err_msg=key)
        clear = np.abs(ref[key]) > 1e-9
        assert np.all((ours[key][clear] < 0) == (ref[key][clear] < 0)), key
        assert 0.05 < np.mean(ref[key] < 0) < 0.95, key  # both cases are exercised


def test_continuous_check_finds_what_10hz_sampling_misses() -> None:
    cell = default_cell()
    plan = plan_order(["mango"], cell)
    dwell = next(s for s in plan.segments if s.kind == "dwell")  # the arm at rest
    q = dwell.q_from
    seg, _ = robot_shapes(cell, q)
    mid = seg[1].mean(axis=0)  # middle of link 2
    # a 2 cm sphere crossing link 2 at 10 m/s, entirely between two 10 Hz samples
    t0 = dwell.start_s + 0.0123
    crossing = constant_velocity("dart", mid + [0, -0.5, 0], mid + [0, 0.5, 0], 0.02, t0, t0 + 0.1)
    ts = np.arange(0.0, plan.cycle_time_s, 0.1)
    qs = plan.evaluate(ts)[0]
    sampled = pair_distances(
        cell,
        [
            p
            for p in __import__("conebot.contacts", fromlist=["x"]).make_pairs(cell, [crossing])
            if p.kind == "sphere"
        ],
        [crossing],
        ts,
        qs,
    )
    assert np.all(sampled > 0)  # the 10 Hz check sees nothing
    rep = check_plan_collisions(plan, cell, [crossing])
    assert not rep.collision_free
    assert rep.first_contact is not None and rep.first_contact.link == "link2"
    assert t0 + 0.04 < rep.first_contact.start_s < t0 + 0.05  # enters 0.45 m into its track
    assert rep.first_contact.end_s - rep.first_contact.start_s == pytest.approx(
        2 * math.sqrt((cell.geometry.link_radius[1] + 0.02) ** 2) / 10, rel=0.05
    )


def test_default_cells_are_collision_free_without_people() -> None:
    for name in ("default", "compact"):
        cell = load_cell(name)
        rep = check_plan_collisions(plan_order(["vanilla", "chocolate", "mango"], cell), cell)
        assert rep.collision_free, (name, rep.first_contact)
        assert rep.min_distance_m > 0


def test_paper_demo_sampled_versus_exact() -> None:
    demo = paper_collision_demo()
    assert len(demo.t) == 40
    hits = np.flatnonzero(demo.paper_hit)
    assert hits.size > 0  # the sphere does hit link 4
    # at these 40 samples the paper's points give the exact verdict...
    assert demo.differing_samples.size == 0
    # ...but the continuous check finds the contact starting between samples
    start, end, link = demo.continuous_intervals[0]
    assert link == "link4"
    first_sampled = demo.t[hits[0]]
    assert start < first_sampled - 0.05 and end > demo.t[hits[-1]]
    # and with the paper's sampling coarser (1 piece per link) a sampled verdict is wrong
    coarse = paper_collision_demo(segments_per_link=0)
    assert coarse.differing_samples.size > 0


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("1,2", "expected 5 fields"),
        ("0,0:1,1,1:0.1:0:1", "X0,Y0,Z0 needs 3"),
        ("0,0,0:1,1,1:-0.2:0:1", "R = -0.2 must be ≥ 0"),
        ("0,0,0:1,1,x:0.1:0:1", "X1,Y1,Z1 = 'x' is not a number"),
        ("0,0,0:1,1,1:0.1:2:1", "T1 = 1.0 must be after T0 = 2.0"),
        ("0,0,0:1,1,1:nan:0:1", "R = 'nan' must be finite"),
    ],
)
def test_bad_sphere_specs(spec: str, match: str) -> None:
    with pytest.raises(InputError, match=match):
        parse_sphere_spec(spec, "s")


def test_tracks(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from conebot import ConfigError

    p = tmp_path / "t.csv"
    p.write_text("t,x,y,z\n0,0,0,1\n0.0333,0.05,0,1\n0.0667,0.1,0,1\n")
    tr = load_track_csv(p, 0.1)
    np.testing.assert_allclose(tr.position(0.05), [0.075, 0, 1], atol=1e-3)
    assert tr.max_speed == pytest.approx(0.05 / 0.0334, rel=1e-2)
    p.write_text("0,0,0,1\n0.1,0,0,1\n0.1,1,0,1\n")
    with pytest.raises(ConfigError, match=r"t\.csv:3: time 0\.1 does not increase"):
        load_track_csv(p, 0.1)
    p.write_text("0,0,0,1\n0.1,nan,0,1\n")
    with pytest.raises(ConfigError, match=r"t\.csv:2: values must be finite"):
        load_track_csv(p, 0.1)


# --- speed and separation monitoring --------------------------------------------------------


def _dense_check(safe, cell: Cell, person: MovingSphere, params: SsmParams) -> float:  # type: ignore[no-untyped-def]
    """Independent re-check between and at the ticks: min over moving instants of d − S_p."""
    from conebot.ssm import _move_params

    t = np.union1d(safe.t, 0.5 * (safe.t[1:] + safe.t[:-1]))
    q, sigma = safe.evaluate(t)
    pairs = [p for p in make_pairs(cell, [person]) if p.kind == "sphere"]
    d = pair_distances(cell, pairs, [person], t, q).min(axis=1)
    rate = np.interp(t, safe.t, safe.rate)
    starts, vb, beta = _move_params(safe.plan, cell, params)
    k = np.clip(np.searchsorted(starts, sigma, side="right") - 1, 0, len(starts) - 1)
    moving = (rate > 0) & np.isfinite(beta[k]) & (vb[k] > 0)
    sp = np.array(
        [
            protective_distance(params, di, ri, vb[ki], beta[ki])
            for di, ri, ki in zip(d, rate, k, strict=True)
        ]
    )
    return float(np.min((d - sp)[moving])) if moving.any() else math.inf


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_ssm_person_walking_through_keeps_the_protective_distance(seed: int) -> None:
    rng = np.random.default_rng(seed)
    cell = load_cell("compact")
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    y0 = 3.0
    x = rng.uniform(0.45, 0.9)
    z = rng.uniform(0.2, 0.5)
    t0 = rng.uniform(0.0, 10.0)
    person = constant_velocity("walker", [x, -y0, z], [x, y0, z], 0.15, t0, t0 + 2 * y0 / 1.6)
    params = SsmParams()
    safe = monitor_plan(plan, cell, [person], params)
    assert _dense_check(safe, cell, person, params) >= -1e-6
    # the path is unchanged: every safe configuration is the plan's at σ
    q, sigma = safe.evaluate(safe.t)
    np.testing.assert_allclose(q, plan.evaluate(sigma)[0], atol=1e-12)
    from conebot import link4_pitch

    assert np.max(np.abs(link4_pitch(cell.arm, q))) <= 1e-9
    assert safe.delay_s >= 0 and np.all(np.diff(safe.sigma) >= 0)


def test_ssm_stops_for_a_person_in_the_path_and_resumes() -> None:
    cell = load_cell("compact")
    plan = plan_order(["vanilla"], cell)
    person = hand_over_station(cell, "vanilla")
    safe = monitor_plan(plan, cell, [person])
    kinds = [e.kind for e in safe.events]
    assert "stop" in kinds and "resume" in kinds
    stop = next(e for e in safe.events if e.kind == "stop")
    resume = next(e for e in safe.events if e.kind == "resume")
    assert resume.t_s > 6.0  # waits while the hand stays
    # while stopped the arm does not move at all
    held = (safe.t > stop.t_s) & (safe.t <= resume.t_s)  # after the tick that reaches 0
    assert np.ptp(safe.sigma[held]) < 1e-12
    assert safe.delay_s > 4.0
    assert safe.sigma[-1] == pytest.approx(plan.cycle_time_s)


def test_ssm_without_people_changes_nothing() -> None:
    cell = load_cell("compact")
    plan = plan_order(["mango"], cell)
    safe = monitor_plan(plan, cell, [])
    assert safe.events == () and abs(safe.delay_s) < 2 * SsmParams().tick_s


def test_ssm_params_are_validated() -> None:
    from conebot import ConfigError

    with pytest.raises(ConfigError, match=r"braking_factor = 1\.0 must be > 1"):
        SsmParams(braking_factor=1.0)
    with pytest.raises(ConfigError, match="reaction_time_s = -1"):
        SsmParams(reaction_time_s=-1)


def test_protective_distance_formula() -> None:
    p = SsmParams(
        reaction_time_s=0.1, intrusion_m=0.2, sensor_uncertainty_m=0.05, robot_uncertainty_m=0.02
    )
    # v_h (T_r + T_s) + v_r T_r + B + C + Z_d + Z_r with T_s = r/β, v_r = r·v_b, B = v_r T_s / 2
    r, vb, beta = 0.5, 2.0, 4.0
    Ts, vr = r / beta, r * vb
    expect = 1.6 * (0.1 + Ts) + vr * 0.1 + vr * Ts / 2 + 0.2 + 0.05 + 0.02
    assert protective_distance(p, 1.0, r, vb, beta) == pytest.approx(expect)
    assert protective_distance(p, 0.3, r, vb, beta) == pytest.approx(expect + 0.4 * (0.1 + Ts))


def test_distance_only_kernel_equals_the_full_one(rng: np.random.Generator) -> None:
    from conebot.collision import capsule_sphere_distance

    a, b, c = rng.normal(size=(3, 5000, 3))
    r, rs = rng.uniform(0, 0.3, (2, 5000))
    b[:10] = a[:10]  # degenerate capsules (points)
    np.testing.assert_allclose(
        capsule_sphere_distance(a, b, r, c, rs), capsule_sphere(a, b, r, c, rs).distance, atol=1e-14
    )
