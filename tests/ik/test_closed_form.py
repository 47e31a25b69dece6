"""Closed-form IK: every branch, FK-verified, single equals batch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot import (
    BRANCHES,
    Arm,
    InputError,
    UnreachableError,
    fk,
    ik,
    ik_batch,
    ik_numeric,
    level_configuration,
    tcp_position,
    workspace_excess,
    wrap_angle,
)
from tests.helpers import random_level, unreachable_targets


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


@pytest.mark.parametrize("shape", [(), (7,), (2, 5)])
def test_batch_takes_any_leading_shape_and_equals_the_loop(
    shape: tuple[int, ...], odd_arm: Arm, rng: np.random.Generator
) -> None:
    from conebot import ik_batch, tcp_position

    n = int(np.prod(shape))
    P = tcp_position(odd_arm, random_level(odd_arm, rng, max(n, 1)))[:n].reshape(*shape, 3)
    b = ik_batch(odd_arm, P)
    assert b.q.shape == (*shape, 4, 4) and b.valid.shape == (*shape, 4)
    flat = ik_batch(odd_arm, P.reshape(-1, 3))
    np.testing.assert_array_equal(b.q.reshape(-1, 4, 4), flat.q)
    np.testing.assert_array_equal(b.valid.reshape(-1, 4), flat.valid)


def _frozen_batch(arm: Arm, P: np.ndarray) -> tuple[np.ndarray, ...]:
    """ik_batch's numpy closed form before its compiled stages (kept here as the reference)."""
    n = P.shape[0]
    Q, valid, within = np.empty((n, 4, 4)), np.empty((n, 4), bool), np.empty((n, 4), bool)
    x, y, z = P[:, 0], P[:, 1], P[:, 2]
    R = np.sqrt(x * x + y * y)
    q1 = np.where(R > 1e-12, np.arctan2(y, x), 0.0)
    v = z - arm.d1
    a2, a3, g = arm.a2, arm.a3, arm.gamma
    lo, hi = abs(a2 - a3), a2 + a3
    qmin, qmax = arm.limits.position_min, arm.limits.position_max
    for k, (base, rho) in enumerate(((q1, R), (q1 + np.pi, -R))):
        u = rho - arm.a4
        D = np.sqrt(u * u + v * v)
        ok = (D - hi <= 1e-12) & (lo - D <= 1e-12)
        so2 = np.maximum((hi - D) * (hi + D), 0.0)
        si2 = np.maximum((D - lo) * (D + lo), 0.0)
        so, si = np.sqrt(so2), np.sqrt(si2)
        s2 = so2 + si2
        emag = 2.0 * np.arctan2(so, si)
        beta = np.arctan2(a3 * (2.0 * so * si / s2), a2 + a3 * ((si2 - so2) / s2))
        at = np.arctan2(v, u) - math.pi / 2
        for j, up in enumerate((True, False)):
            sign = np.where((u >= 0) == up, -1.0, 1.0)
            q2 = at - sign * beta
            q3 = sign * emag + (math.pi / 2 + g)
            b = np.stack(
                [wrap_angle(base), wrap_angle(q2), wrap_angle(q3), wrap_angle(g - q2 - q3)], axis=-1
            )
            Q[:, 2 * k + j] = b
            valid[:, 2 * k + j] = ok
            within[:, 2 * k + j] = ok & np.all((b >= qmin) & (b <= qmax), axis=-1)
    Q[~valid] = np.nan
    qv = np.nan_to_num(Q)
    perr = np.linalg.norm(tcp_position(arm, qv) - P[:, None, :], axis=-1)
    pitch = np.abs(wrap_angle(qv[..., 1] + qv[..., 2] + qv[..., 3] - g))
    perr[~valid] = pitch[~valid] = np.nan
    return Q, valid, within, perr, pitch


@pytest.mark.parametrize("fixture", ["arm", "odd_arm"])
def test_batch_is_the_former_numpy_closed_form_bit_for_bit(
    fixture: str, request: pytest.FixtureRequest, rng: np.random.Generator
) -> None:
    arm = request.getfixturevalue(fixture)
    axis = [[0.0, 0.0, 1.3], [0.0, 0.0, 0.2]]  # on the base axis
    P = np.concatenate(
        [tcp_position(arm, random_level(arm, rng, 20_000)), rng.uniform(-3, 3, (2000, 3)), axis]
    )
    b = ik_batch(arm, P)
    for got, ref in zip(
        (b.q, b.valid, b.within_limits, b.position_error_m, b.pitch_error_rad),
        _frozen_batch(arm, P),
        strict=True,
    ):
        np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(ik_batch(arm, P, verify=False).q, b.q)


def test_single_solutions_carry_their_fk_verified_errors(
    arm: Arm, rng: np.random.Generator
) -> None:
    """The inlined FK check of ik() gives exactly what solution.verified computes."""
    from conebot.ik.solution import verified

    for p in np.concatenate(
        [tcp_position(arm, random_level(arm, rng, 300)), rng.uniform(-2, 2, (300, 3))]
    ):
        try:
            sols = ik(arm, p)
        except UnreachableError:
            continue
        for s in sols:
            ref = verified(arm, s.q.tolist(), tuple(p.tolist()), s.branch, 1e-9)
            assert s[2:6] == ref[2:6] and s.note == ref.note
            assert not s.q.flags.writeable
