"""The laws along a path under the cone bound, against closed forms, ruckig and toppra."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.planning.legs import max_cone_accel, path_accel, shaped_law
from conebot.trajectory import plan_move
from conebot.trajectory.laws import jerk_limited, trapezoid
from conebot.trajectory.move import path_bounds
from conebot.trajectory.profile import evaluate
from conebot.trajectory.topp import (
    MARGIN,
    accel_interval,
    cone_law,
    toppra_law,
    toppra_lower_bound,
)


def _line(n: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """p̈ = s̈ along x: the cone bound is a plain |s̈| ≤ A."""
    return np.tile([1.0, 0.0, 0.0], (n, 1)), np.zeros((n, 3))


def test_the_interval_edges_are_where_the_bound_is_met_exactly() -> None:
    rng = np.random.default_rng(3)
    for _ in range(2000):
        b, c = rng.normal(size=3), rng.normal(size=3)
        sd, A = rng.uniform(0, 2), rng.uniform(0.5, 5)
        lo, hi = accel_interval(b @ b, b @ c, c @ c, sd, A)
        norm = [np.linalg.norm(b * x + c * sd * sd) for x in (lo, hi)]
        if lo <= hi:
            np.testing.assert_allclose(norm, [A, A], rtol=1e-9)
            mid = 0.5 * (lo + hi)
            assert np.linalg.norm(b * mid + c * sd * sd) <= A
        else:  # empty: no s̈ brings |c·ṡ²| back inside the ball
            xs = np.linspace(-50, 50, 2001)
            assert np.min(np.linalg.norm(b[None] * xs[:, None] + c * sd * sd, axis=1)) > A * 0.99


@pytest.mark.parametrize(
    ("A", "v", "j"),
    [(2.0, math.inf, 100.0), (2.0, 1.2, 50.0), (5.0, math.inf, 20.0), (0.5, 0.4, 3.0)],
)
def test_on_a_constant_bound_the_shooting_law_is_ruckigs_optimum(
    A: float, v: float, j: float
) -> None:
    """With |s̈| ≤ A constant the problem is the 1-D jerk-limited one that ruckig solves
    exactly: the shooting law is as fast, to the margin it keeps (2e-4) and the tick."""
    b, c = _line()
    prof = cone_law(b, c, A, v, 10.0, j)
    assert prof is not None
    ref = jerk_limited(1.0, v, A, j).duration
    assert ref <= prof.duration <= ref * (1 + 2 * MARGIN)
    # limits at every breakpoint and at every velocity extremum inside a piece
    assert max(abs(x) for x in prof.j) <= j * (1 + 1e-12)
    assert max(abs(x) for x in prof.a) <= A
    assert prof.peak_speed() <= v
    assert prof.p[-1] == pytest.approx(1.0, abs=1e-14)
    assert abs(prof.v[-1]) < 1e-12 and abs(prof.a[-1]) < 1e-9
    t = np.linspace(0, prof.duration, 5001)
    s, _, sdd, _ = evaluate(prof, t)
    assert np.all(np.diff(s) >= -1e-15) and np.max(np.abs(sdd)) <= A


def test_toppra_law_is_the_trapezoid_on_a_constant_bound() -> None:
    b, c = _line()
    prof = toppra_law(b, c, 2.0, 1.2, 10.0)
    assert prof is not None
    ref = trapezoid(1.0, 1.2, 2.0).duration
    # toppra's polytope stands inside the ball (cos of its covering angle ≈ 0.957): slower by
    # at most 1/√0.957 on the acceleration phases, and never faster than the optimum
    assert ref <= prof.duration <= ref * 1.03
    assert max(abs(x) for x in prof.a) <= 2.0 and prof.peak_speed() <= 1.2
    assert prof.p[-1] == pytest.approx(1.0, abs=1e-12)


@pytest.fixture(scope="module")
def compact_moves() -> list[tuple[object, object]]:
    import conebot

    cell = load_cell("compact")
    plan = conebot.plan_order(["vanilla", "chocolate", "mango"], cell)
    raw = [plan_move(s.q_from, s.q_to, cell.arm.limits, "jerk") for s in plan.moves]
    return [(cell, m) for m in raw]


def test_on_the_compact_cell_shaped_beats_uniform_and_respects_the_lower_bound(
    compact_moves: list[tuple[object, object]],
) -> None:
    """Each move of the 3-flavor order: toppra's acceleration-only bound ≤ the jerk-limited
    shaped law < the uniform slow-down, and the shaped law keeps every bound exactly."""
    for cell, mv in compact_moves:
        A = cell.cone_accel_max_mps2  # type: ignore[attr-defined]
        k = math.sqrt(max_cone_accel(cell, mv) / A)  # type: ignore[arg-type]
        uniform = mv.duration * k  # type: ignore[attr-defined]
        shaped = shaped_law(cell, mv)  # type: ignore[arg-type]
        assert shaped is not None
        b, c = path_accel(cell, mv)  # type: ignore[arg-type]
        v, a, j = path_bounds(mv.delta, cell.arm.limits)  # type: ignore[attr-defined]
        lower = toppra_lower_bound(b, c, A, v, a)
        assert lower < shaped.duration < uniform - 0.02
        assert max_cone_accel(cell, shaped) <= A  # type: ignore[arg-type]
        assert max(abs(x) for x in shaped.profile.j) <= j * (1 + 1e-12)
        assert max(abs(x) for x in shaped.profile.a) <= a


def test_position_at_is_evaluate_to_round_off() -> None:
    """The scalar path the SSM tick uses gives what the array path gives, on shaped laws and
    7-phase profiles, at random times, at every breakpoint and outside: the same bits wherever
    numpy's τ**3 is libm's pow(τ, 3) (it is here; numpy's SIMD power, on CPUs that have one,
    can differ in the last bit), and to one rounding of the cubic term everywhere."""
    from conebot.trajectory.profile import from_pieces

    rng = np.random.default_rng(11)
    b, c = _line()
    profiles = [cone_law(b, c, 2.0, 1.2, 10.0, 50.0), jerk_limited(1.0, 0.5, 2.0, 9.0)]
    for _ in range(20):
        n = int(rng.integers(1, 9))
        profiles.append(
            from_pieces(
                rng.uniform(0, 1, n).tolist(),
                rng.normal(0, 3, n).tolist(),
                rng.normal(0, 2, n).tolist(),
            )
        )
    for prof in profiles:
        assert prof is not None
        t = np.concatenate([rng.uniform(-0.5, prof.duration + 0.5, 300), np.asarray(prof.t)])
        ref = evaluate(prof, t)[0]
        got = np.array([prof.position_at(float(x)) for x in t])
        cubic = np.abs(np.asarray(prof.j)).max() * prof.duration**3 / 6 if prof.j else 0.0
        tol = 2 * np.finfo(float).eps * (np.abs(ref) + cubic)
        assert np.all(np.abs(got - ref) <= tol)
        # the piece and τ as evaluate finds them; where both cubes agree, every other
        # operation is the same IEEE one (τ = 0 at the breakpoints: always some)
        tc = np.clip(t, 0.0, prof.t[-1])
        k = np.clip(np.searchsorted(prof.t, tc, side="right") - 1, 0, len(prof.j) - 1)
        tau = tc - np.asarray(prof.t)[k]
        same_cube = tau**3 == np.array([x**3 for x in tau.tolist()])
        np.testing.assert_array_equal(got[same_cube], ref[same_cube])
