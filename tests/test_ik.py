"""Inverse kinematics: closed form (every branch), LM, the paper's method, oracles."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles import rtb_robot

from conebot import (
    BRANCHES,
    Arm,
    InputError,
    UnreachableError,
    fk,
    ik,
    ik_batch,
    ik_numeric,
    ik_numeric_batch,
    level_configuration,
    tcp_position,
    workspace_excess,
    wrap_angle,
)
from conebot.paper import PAPER_TARGET, reproduce_paper_numeric_ik


def random_level(arm: Arm, rng: np.random.Generator, n: int) -> np.ndarray:
    return wrap_angle(level_configuration(arm, rng.uniform(-math.pi, math.pi, (n, 3))))


def unreachable_targets(arm: Arm, rng: np.random.Generator, n: int) -> np.ndarray:
    """Targets outside the workspace: random points, kept only where the exact distance > 0."""
    P = rng.uniform(-6, 6, (4 * n, 3))
    far = workspace_excess(arm, P) > 1e-6
    # inside the inner hole too (folded-elbow side) for arms with a2 ≠ a3
    return P[far][:n]


@pytest.mark.parametrize("fixture", ["arm", "odd_arm"])
def test_closed_form_on_1e5_random_reachable_targets(
    fixture: str, request: pytest.FixtureRequest, rng: np.random.Generator
) -> None:
    a: Arm = request.getfixturevalue(fixture)
    q = random_level(a, rng, 100_000)
    P = tcp_position(a, q)
    sol = ik_batch(a, P)
    assert sol.valid.any(axis=1).all()  # 100 % success
    assert np.nanmax(sol.position_error_m) <= 1e-12
    assert np.nanmax(sol.pitch_error_rad) <= 1e-12
    # every valid branch is verified again by the public FK
    Qv = sol.q[sol.valid]
    Pv = np.repeat(P[:, None, :], 4, axis=1)[sol.valid]
    assert np.max(np.linalg.norm(fk(a, Qv)[:, :3, 3] - Pv, axis=1)) <= 1e-12
    # the generating q is among the solutions (mod 2π)
    diff = np.abs(wrap_angle(sol.q - q[:, None, :])).max(axis=2)
    assert np.nanmin(np.where(sol.valid, diff, np.inf), axis=1).max() < 1e-9


@pytest.mark.parametrize("elbow", [1e-9, -1e-9, 1e-5, math.pi - 1e-9, -math.pi + 1e-7])
def test_closed_form_is_accurate_next_to_the_elbow_singularities(
    odd_arm: Arm, elbow: float, rng: np.random.Generator
) -> None:
    qt = rng.uniform(-math.pi, math.pi, (2000, 3))
    qt[:, 2] = elbow + math.pi / 2 + odd_arm.gamma
    P = tcp_position(odd_arm, level_configuration(odd_arm, qt))
    sol = ik_batch(odd_arm, P)
    assert sol.valid.any(axis=1).all()
    assert np.nanmax(sol.position_error_m) <= 1e-12


def test_single_equals_batch(odd_arm: Arm, rng: np.random.Generator) -> None:
    P = tcp_position(odd_arm, random_level(odd_arm, rng, 300))
    batch = ik_batch(odd_arm, P)
    for k, p in enumerate(P):
        sols = ik(odd_arm, p)
        names = [s.branch for s in sols]
        assert names == [b for b, v in zip(BRANCHES, batch.valid[k], strict=True) if v]
        for s in sols:
            j = BRANCHES.index(s.branch)
            np.testing.assert_allclose(s.q, batch.q[k, j], atol=1e-12)
            assert s.position_error_m <= 1e-12 and s.pitch_error_rad <= 1e-12
            assert s.within_limits == batch.within_limits[k, j]


def test_four_branches_are_distinct_and_named(arm: Arm) -> None:
    sols = ik(arm, [0.5, 0.2, 1.3])
    assert [s.branch for s in sols] == list(BRANCHES)
    Q = np.array([s.q for s in sols])
    assert np.linalg.matrix_rank(Q - Q[0]) >= 2
    # front faces the target, back is turned by π
    az = math.atan2(0.2, 0.5)
    assert sols[0].q[0] == pytest.approx(az) and sols[2].q[0] == pytest.approx(az - math.pi)
    # elbow up: the elbow (origin of frame 2) is above the shoulder-wrist line
    from conebot import frames

    for s in sols:
        F = frames(arm, s.q)
        o1, o2, o3 = F[1, :3, 3], F[2, :3, 3], F[3, :3, 3]
        t = np.dot(o2 - o1, o3 - o1) / np.dot(o3 - o1, o3 - o1)
        above = o2[2] > (o1 + t * (o3 - o1))[2]
        assert above == s.branch.endswith("up"), s.branch


def test_sorted_by_distance_to_q_ref(arm: Arm) -> None:
    sols = ik(arm, [0.5, 0.2, 1.3])
    target = sols[3].q + 0.01
    ranked = ik(arm, [0.5, 0.2, 1.3], q_ref=target)
    assert ranked[0].branch == sols[3].branch
    d = [np.linalg.norm(wrap_angle(s.q - target)) for s in ranked]
    assert d == sorted(d)


def test_base_axis_takes_q1_from_q_ref(arm: Arm) -> None:
    # level TCP on the base axis: wrist at radial -a4, e.g. p = (0, 0, 1.6)
    sols = ik(arm, [0.0, 0.0, 1.6], q_ref=[0.7, 0, 0, 0])
    assert sols and all("base axis" in s.note and "q_ref" in s.note for s in sols)
    assert {round(abs(float(wrap_angle(s.q[0] - 0.7))), 9) for s in sols} <= {
        0.0,
        round(math.pi, 9),
    }
    assert max(s.position_error_m for s in sols) < 1e-12
    default = ik(arm, [0.0, 0.0, 1.6])
    assert all("default 0" in s.note for s in default)


def test_unreachable_raises_with_distance(arm: Arm) -> None:
    # p = (5, 0, d1): front wrist at u = 4 m, 2 m beyond a2 + a3; the back one is 4 m beyond
    with pytest.raises(UnreachableError, match=r"outside the level-cone workspace .* by 2 m"):
        ik(arm, [5.0, 0.0, 1.0])
    assert float(workspace_excess(arm, [5.0, 0.0, 1.0])) == pytest.approx(2.0)


def test_workspace_excess_is_zero_exactly_on_reachable_points(
    odd_arm: Arm, rng: np.random.Generator
) -> None:
    P = tcp_position(odd_arm, random_level(odd_arm, rng, 5000))
    assert np.max(workspace_excess(odd_arm, P)) < 1e-12
    U = unreachable_targets(odd_arm, rng, 500)
    assert not ik_batch(odd_arm, U).valid.any()


@pytest.mark.parametrize(
    "bad", [[0, 0, float("nan")], [float("inf"), 0, 0], [1, 2], "xyz", [[1, 2, 3], [1, 2, 3]]]
)
def test_bad_targets(arm: Arm, bad: object) -> None:
    with pytest.raises(InputError):
        ik(arm, bad)  # type: ignore[arg-type]
    with pytest.raises(InputError):
        ik_numeric(arm, bad, [0, 0, 0, 0])  # type: ignore[arg-type]


def test_bad_method_and_tolerance(arm: Arm) -> None:
    with pytest.raises(InputError, match="method must be 'lm' or 'paper'"):
        ik_numeric(arm, [1, 0, 1], [0, 0, 0, 0], method="newton")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="tol must be finite and > 0"):
        ik_numeric(arm, [1, 0, 1], [0, 0, 0, 0], tol=0.0)


def test_lm_on_1e4_targets_from_home(arm: Arm, rng: np.random.Generator) -> None:
    P = tcp_position(arm, random_level(arm, rng, 10_000))
    q, conv, it = ik_numeric_batch(arm, P, np.zeros(4))
    assert conv.all()
    err = np.linalg.norm(tcp_position(arm, q) - P, axis=1)
    assert err.max() <= 1e-10
    pitch = np.abs(wrap_angle(q[:, 1] + q[:, 2] + q[:, 3] - arm.gamma))
    assert pitch.max() <= 1e-10
    assert np.median(it) <= 10


def test_lm_never_reports_success_on_unreachable_targets(
    odd_arm: Arm, rng: np.random.Generator
) -> None:
    U = unreachable_targets(odd_arm, rng, 1000)
    assert len(U) == 1000
    _, conv, _ = ik_numeric_batch(odd_arm, U, np.zeros(4), max_searches=3)
    assert not conv.any()
    s = ik_numeric(odd_arm, U[0], [0, 0, 0, 0], max_searches=2)
    assert not s.converged and s.position_error_m > 1e-6 and "did not converge" in s.note


def test_lm_converges_to_nearest_closed_form_branch(odd_arm: Arm, rng: np.random.Generator) -> None:
    for p in tcp_position(odd_arm, random_level(odd_arm, rng, 40)):
        for s in ik(odd_arm, p):
            q0 = s.q + rng.normal(0, 0.05, 4)
            num = ik_numeric(odd_arm, p, q0)
            assert num.converged and num.position_error_m <= 1e-10
            np.testing.assert_allclose(wrap_angle(num.q - s.q), 0, atol=1e-8)


def test_single_lm_equals_batched_lm(odd_arm: Arm, rng: np.random.Generator) -> None:
    P = tcp_position(odd_arm, random_level(odd_arm, rng, 50))
    q, conv, it = ik_numeric_batch(odd_arm, P, np.zeros(4), max_searches=1)
    for k in np.flatnonzero(conv):
        s = ik_numeric(odd_arm, P[k], np.zeros(4), max_searches=1)
        assert s.iterations == it[k]
        np.testing.assert_allclose(s.q, q[k], atol=1e-12)


def test_structured_lm_step_equals_dense_step(odd_arm: Arm, rng: np.random.Generator) -> None:
    from conebot.ik import LM_DAMPING_BIAS, LM_ERROR_WEIGHT, _lm_step, _task_jac, _task_residual

    q = rng.uniform(-3, 3, (500, 4))
    P = rng.uniform(-1, 1, (500, 3))
    e, dq = _lm_step(odd_arm, q, P)
    e_ref = _task_residual(odd_arm, q, P)
    J = _task_jac(odd_arm, q)
    lam = LM_ERROR_WEIGHT * 0.5 * np.sum(e_ref**2, axis=1) + LM_DAMPING_BIAS
    JT = J.swapaxes(1, 2)
    dq_ref = np.linalg.solve(JT @ J + lam[:, None, None] * np.eye(4), (JT @ e_ref[..., None]))
    np.testing.assert_allclose(e, e_ref, atol=1e-14)
    np.testing.assert_allclose(dq, dq_ref[..., 0], atol=1e-10)


def test_agrees_with_rtb_ik_lm_on_the_full_level_pose(arm: Arm, rng: np.random.Generator) -> None:
    """rtb's C++ LM on the full 6-D level pose lands on one of our closed-form solutions,
    and so does our LM; started near the same q they find the same solution."""
    ets = rtb_robot(arm).ets()
    agree = 0
    for q_true in random_level(arm, rng, 100):
        T = fk(arm, q_true)  # full 6-D level pose: orientation fixes q1 and the level
        closed = np.array([s.q for s in ik(arm, T[:3, 3])])
        q0 = q_true + rng.normal(0, 0.05, 4)
        ref = ets.ik_LM(T, q0=q0, ilimit=500, slimit=1, tol=1e-26, k=1e-8, method="sugihara")
        assert ref.success
        d_ref = np.abs(wrap_angle(closed - np.asarray(ref.q))).max(axis=1)
        assert d_ref.min() < 1e-8
        s = ik_numeric(arm, T[:3, 3], q0)
        d_ours = np.abs(wrap_angle(closed - s.q)).max(axis=1)
        assert s.converged and d_ours.min() < 1e-8
        agree += int(np.argmin(d_ref) == np.argmin(d_ours))
    assert agree >= 95


def test_paper_method_on_the_real_arm_reports_its_real_error(arm: Arm) -> None:
    s = ik_numeric(arm, PAPER_TARGET, [0, 0, 0, 0], method="paper")
    # the loop stops under its 0.1 m threshold, then the q4 overwrite moves the TCP
    assert not s.converged
    assert s.position_error_m == pytest.approx(
        float(np.linalg.norm(tcp_position(arm, s.q) - PAPER_TARGET))
    )
    assert s.position_error_m > 0.5
    assert s.pitch_error_rad < 1e-12  # γ = π/4: the paper's level formula happens to hold


def test_paper_printed_run_is_reproduced_on_its_own_models() -> None:
    run = reproduce_paper_numeric_ik()
    np.testing.assert_allclose(run.q_loop, [0.7646, 0.7646, 0.1528, -1.1213], atol=5e-5)
    assert run.best_error_m == pytest.approx(0.4005, abs=5e-5)
    assert run.q_final[3] == pytest.approx(-0.1320, abs=5e-5)
    np.testing.assert_allclose(run.tcp_final_paper_model, [0.3470, 1.5148, 1.0234], atol=5e-5)
