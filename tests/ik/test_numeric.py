"""Numerical IK: LM to machine precision, never a false success; the paper's method fails."""

from __future__ import annotations

import numpy as np
import pytest

from conebot import (
    Arm,
    InputError,
    fk,
    ik,
    ik_numeric,
    ik_numeric_batch,
    jacobian,
    tcp_position,
    wrap_angle,
)
from conebot.paper import PAPER_TARGET
from tests.helpers import random_level, unreachable_targets
from tests.oracles import rtb_robot


def test_bad_method_and_tolerance(arm: Arm) -> None:
    with pytest.raises(InputError, match="method = 'newton' is invalid; allowed: 'lm' or 'paper'"):
        ik_numeric(arm, [1, 0, 1], [0, 0, 0, 0], method="newton")  # type: ignore[arg-type]
    with pytest.raises(InputError, match=r"tol = 0.0 is invalid; allowed: finite and > 0"):
        ik_numeric(arm, [1, 0, 1], [0, 0, 0, 0], tol=0.0)


def test_lm_on_1e4_targets_from_home(arm: Arm, rng: np.random.Generator) -> None:
    P = tcp_position(arm, random_level(arm, rng, 10_000))
    r = ik_numeric_batch(arm, P, np.zeros(4))
    q, conv, it = r.q, r.converged, r.iterations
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
    conv = ik_numeric_batch(odd_arm, U, np.zeros(4), max_searches=3).converged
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
    r = ik_numeric_batch(odd_arm, P, np.zeros(4), max_searches=1)
    q, conv, it = r.q, r.converged, r.iterations
    for k in np.flatnonzero(conv):
        s = ik_numeric(odd_arm, P[k], np.zeros(4), max_searches=1)
        assert s.iterations == it[k]
        np.testing.assert_allclose(s.q, q[k], atol=1e-12)


def test_structured_lm_step_equals_dense_step(odd_arm: Arm, rng: np.random.Generator) -> None:
    from conebot.ik.numeric import LM_DAMPING_BIAS, LM_ERROR_WEIGHT, _lm_step

    q = rng.uniform(-3, 3, (500, 4))
    P = rng.uniform(-1, 1, (500, 3))
    e, dq = _lm_step(odd_arm, q, P)
    pitch = wrap_angle(q[:, 1] + q[:, 2] + q[:, 3] - odd_arm.gamma)
    e_ref = np.concatenate([P - tcp_position(odd_arm, q), -pitch[:, None]], axis=1)
    pitch_row = np.broadcast_to([[0.0, 1.0, 1.0, 1.0]], (500, 1, 4))  # d(pitch)/dq
    J = np.concatenate([jacobian(odd_arm, q)[:, :3], pitch_row], axis=1)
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


def test_numeric_batch_takes_any_leading_shape(odd_arm: Arm, rng: np.random.Generator) -> None:
    P = tcp_position(odd_arm, random_level(odd_arm, rng, 6)).reshape(2, 3, 3)
    r = ik_numeric_batch(odd_arm, P, np.zeros(4))
    assert r.q.shape == (2, 3, 4) and r.converged.shape == (2, 3)
    flat = ik_numeric_batch(odd_arm, P.reshape(-1, 3), np.zeros(4))
    np.testing.assert_array_equal(r.q.reshape(-1, 4), flat.q)
    assert r.converged.all() and np.all(r.position_error_m <= 1e-10)
    with pytest.raises(InputError, match="does not broadcast"):
        ik_numeric_batch(odd_arm, P, np.zeros((5, 4)))
