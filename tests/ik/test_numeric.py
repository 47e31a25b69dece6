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
    """Bit for bit, restarts and unreachable targets included: each target has its own restarts."""
    P = tcp_position(odd_arm, random_level(odd_arm, rng, 150))
    P[:30] = rng.uniform(-3, 3, (30, 3))  # some unreachable: they restart until they give up
    Q0 = rng.uniform(-3, 3, (150, 4))
    r = ik_numeric_batch(odd_arm, P, Q0, max_searches=4)
    assert 0 < r.converged.sum() < 150 and r.iterations.max() > 30  # restarts happened
    for k in range(150):
        s = ik_numeric(odd_arm, P[k], Q0[k], max_searches=4)
        assert s.iterations == r.iterations[k] and s.converged == r.converged[k]
        np.testing.assert_array_equal(s.q, r.q[k])
        assert s.position_error_m == r.position_error_m[k]
        assert s.pitch_error_rad == r.pitch_error_rad[k]


def _frozen_lm_single(arm, p, q0, tol, max_iterations, max_searches, seed):  # type: ignore[no-untyped-def]
    """The scalar LM of conebot ≤ 0.x before its compiled kernel (kept here as the reference)."""
    import math

    from conebot.model.planar import cos_sin_scalar, pitch, tail_sums

    d1 = arm.d1
    lo, hi = arm.limits.position_min, arm.limits.position_max
    px, py, pz = p
    q = [min(max(wrap_angle(v), lo[j]), hi[j]) for j, v in enumerate(q0)]
    gen = None
    iters = in_search = 0
    searches = 1
    while True:
        q1, q2, q3, q4 = q
        c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin_scalar(arm, q1, q2, q3, q4)
        rho, r34, r4, hs, h34, h4 = tail_sums(arm, c2, s2, c3, s3, c4, s4)
        ex, ey, ez = px - c1 * rho, py - s1 * rho, pz - d1 - hs
        ep = -wrap_angle(pitch(arm, q2, q3, q4))
        if math.sqrt(ex * ex + ey * ey + ez * ez) <= tol and abs(ep) <= tol:
            return q, iters
        if in_search >= max_iterations:
            if searches >= max_searches:
                return q, iters
            if gen is None:
                gen = np.random.default_rng(seed)
            q = gen.uniform(lo, hi).tolist()
            in_search = 0
            searches += 1
            continue
        lam = 0.2 * 0.5 * (ex * ex + ey * ey + ez * ez + ep * ep) + 1e-9
        w = -c1 * ex - s1 * ey
        g1, g2, g3 = hs * w + rho * ez + ep, h34 * w + r34 * ez + ep, h4 * w + r4 * ez + ep
        A = hs * hs + rho * rho + 1.0 + lam
        B = hs * h34 + rho * r34 + 1.0
        C = hs * h4 + rho * r4 + 1.0
        D = h34 * h34 + r34 * r34 + 1.0 + lam
        E = h34 * h4 + r34 * r4 + 1.0
        F = h4 * h4 + r4 * r4 + 1.0 + lam
        l11 = math.sqrt(A)
        l21, l31 = B / l11, C / l11
        l22 = math.sqrt(D - l21 * l21)
        l32 = (E - l31 * l21) / l22
        l33 = math.sqrt(F - l31 * l31 - l32 * l32)
        y1 = g1 / l11
        y2 = (g2 - l21 * y1) / l22
        y3 = (g3 - l31 * y1 - l32 * y2) / l33
        x3 = y3 / l33
        x2 = (y2 - l32 * x3) / l22
        x1 = (y1 - l21 * x2 - l31 * x3) / l11
        d0 = rho * (c1 * ey - s1 * ex) / (rho * rho + lam)
        q = [
            min(max(wrap_angle(v + d), lo[j]), hi[j])
            for j, (v, d) in enumerate(zip(q, (d0, x1, x2, x3), strict=True))
        ]
        iters += 1
        in_search += 1


def test_compiled_lm_equals_the_former_scalar_lm(odd_arm: Arm, rng: np.random.Generator) -> None:
    P = tcp_position(odd_arm, random_level(odd_arm, rng, 120))
    P[:20] = rng.uniform(-3, 3, (20, 3))
    Q0 = rng.uniform(-3, 3, (120, 4))
    for p, q0 in zip(P, Q0, strict=True):
        s = ik_numeric(odd_arm, p, q0, max_searches=3, seed=7)
        q_ref, it_ref = _frozen_lm_single(odd_arm, tuple(p), q0.tolist(), 1e-10, 30, 3, 7)
        assert s.iterations == it_ref
        np.testing.assert_array_equal(s.q, [wrap_angle(v) for v in q_ref])


def test_structured_lm_step_equals_dense_step(odd_arm: Arm, rng: np.random.Generator) -> None:
    """One LM iteration of the kernel against the dense (JᵀJ + λI)⁻¹Jᵀe step."""
    from conebot.ik.numeric import LM_DAMPING_BIAS, LM_ERROR_WEIGHT, _solve

    lo, hi = odd_arm.limits.position_min, odd_arm.limits.position_max
    q = rng.uniform(np.maximum(lo, -3), np.minimum(hi, 3), (500, 4))
    P = rng.uniform(-1, 1, (500, 3))
    q1, it, _ = _solve(odd_arm, P, q, 1e-10, 1, 1, 0)
    assert np.all(it == 1)
    pitch = wrap_angle(q[:, 1] + q[:, 2] + q[:, 3] - odd_arm.gamma)
    e_ref = np.concatenate([P - tcp_position(odd_arm, q), -pitch[:, None]], axis=1)
    pitch_row = np.broadcast_to([[0.0, 1.0, 1.0, 1.0]], (500, 1, 4))  # d(pitch)/dq
    J = np.concatenate([jacobian(odd_arm, q)[:, :3], pitch_row], axis=1)
    lam = LM_ERROR_WEIGHT * 0.5 * np.sum(e_ref**2, axis=1) + LM_DAMPING_BIAS
    JT = J.swapaxes(1, 2)
    dq_ref = np.linalg.solve(JT @ J + lam[:, None, None] * np.eye(4), (JT @ e_ref[..., None]))
    q_ref = np.clip(wrap_angle(q + dq_ref[..., 0]), lo, hi)
    np.testing.assert_allclose(wrap_angle(q1 - q_ref), 0, atol=1e-10)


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
