"""FK and Jacobians against rtb, pinocchio, the generic DH product and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

import conebot
from conebot import (
    Arm,
    InputError,
    chain_fk,
    chain_frames,
    chain_jacobian,
    dh_chain,
    fk,
    frames,
    jacobian,
    level_configuration,
    task_jacobian,
    tcp_position,
)
from tests.oracles import pin_model, rtb_robot

SHAPES = [(), (7,), (3, 5)]


def random_q(rng: np.random.Generator, shape: tuple[int, ...] = ()) -> np.ndarray:
    return rng.uniform(-math.pi, math.pi, (*shape, 4))


def test_home_pose_matches_seed_readme(arm: Arm) -> None:
    # shared/seed/README.md: at q = 0 the tool is at (1.4142, 0, 0.5858), x4 45° below level
    T = fk(arm, [0, 0, 0, 0])
    np.testing.assert_allclose(T[:3, 3], [math.sqrt(2), 0, 2 - math.sqrt(2)], atol=1e-12)
    np.testing.assert_allclose(T[:3, 0], [math.sqrt(0.5), 0, -math.sqrt(0.5)], atol=1e-12)


@pytest.mark.parametrize("fixture", ["arm", "odd_arm"])
def test_fk_and_jacobian_match_rtb(
    fixture: str, request: pytest.FixtureRequest, rng: np.random.Generator
) -> None:
    a: Arm = request.getfixturevalue(fixture)
    robot = rtb_robot(a)
    for q in random_q(rng, (50,)):
        np.testing.assert_allclose(fk(a, q), robot.fkine(q).A, atol=1e-12)
        np.testing.assert_allclose(jacobian(a, q), robot.jacob0(q), atol=1e-12)


@pytest.mark.parametrize("fixture", ["arm", "odd_arm"])
def test_fk_and_jacobian_match_pinocchio(
    fixture: str, request: pytest.FixtureRequest, rng: np.random.Generator
) -> None:
    import pinocchio as pin

    a: Arm = request.getfixturevalue(fixture)
    model = pin_model(a)
    data = model.createData()
    fid = model.getFrameId("tcp")
    for q in random_q(rng, (50,)):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(fk(a, q), data.oMf[fid].homogeneous, atol=1e-12)
        pin.computeJointJacobians(model, data, q)
        Jp = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jacobian(a, q), Jp, atol=1e-12)


def test_closed_form_equals_generic_dh_chain(odd_arm: Arm, rng: np.random.Generator) -> None:
    q = random_q(rng, (200,))
    chain = dh_chain(odd_arm)
    np.testing.assert_allclose(frames(odd_arm, q), chain_frames(chain, q), atol=1e-12)
    np.testing.assert_allclose(jacobian(odd_arm, q), chain_jacobian(chain, q), atol=1e-12)
    np.testing.assert_allclose(fk(odd_arm, q), chain_fk(chain, q), atol=1e-12)


def test_jacobian_linear_rows_match_finite_differences(
    odd_arm: Arm, rng: np.random.Generator
) -> None:
    h = 1e-6
    for q in random_q(rng, (20,)):
        J = jacobian(odd_arm, q)
        for i in range(4):
            dq = np.zeros(4)
            dq[i] = h
            dp = (tcp_position(odd_arm, q + dq) - tcp_position(odd_arm, q - dq)) / (2 * h)
            np.testing.assert_allclose(J[:3, i], dp, atol=1e-8)
            # angular: R(q+h) ≈ (I + [ω]×h) R(q)
            dR = (fk(odd_arm, q + dq)[:3, :3] - fk(odd_arm, q - dq)[:3, :3]) / (2 * h)
            W = dR @ fk(odd_arm, q)[:3, :3].T
            np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], J[3:, i], atol=1e-8)


def test_task_jacobian_matches_finite_differences(odd_arm: Arm, rng: np.random.Generator) -> None:
    h = 1e-6
    for qt in rng.uniform(-3, 3, (20, 3)):
        Jt = task_jacobian(odd_arm, qt)
        for i in range(3):
            d = np.zeros(3)
            d[i] = h
            p_plus = tcp_position(odd_arm, level_configuration(odd_arm, qt + d))
            p_minus = tcp_position(odd_arm, level_configuration(odd_arm, qt - d))
            np.testing.assert_allclose(Jt[:, i], (p_plus - p_minus) / (2 * h), atol=1e-8)


@pytest.mark.parametrize("shape", SHAPES)
def test_batch_equals_loop(shape: tuple[int, ...], odd_arm: Arm, rng: np.random.Generator) -> None:
    q = random_q(rng, shape)
    flat = q.reshape(-1, 4)
    for func, tail in ((fk, (4, 4)), (frames, (5, 4, 4)), (jacobian, (6, 4))):
        out = func(odd_arm, q)
        assert out.shape == (*shape, *tail)
        loop = np.stack([func(odd_arm, row) for row in flat]).reshape(*shape, *tail)
        np.testing.assert_allclose(out, loop, rtol=0, atol=1e-15)
    qt = q[..., :3]
    out = task_jacobian(odd_arm, qt)
    loop = np.stack([task_jacobian(odd_arm, row) for row in qt.reshape(-1, 3)])
    np.testing.assert_allclose(out, loop.reshape(*shape, 3, 3), atol=1e-15)


def test_batched_fk_crosses_chunk_boundary(arm: Arm, rng: np.random.Generator) -> None:
    q = random_q(rng, (conebot.model.kinematics.CHUNK + 37,))
    np.testing.assert_allclose(fk(arm, q)[-5:], chain_fk(dh_chain(arm), q[-5:]), atol=1e-12)


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ([0, 0, 0], r"shape \(\.\.\., 4\)"),
        ([0, 0, float("nan"), 0], "finite"),
        ([0, 0, float("inf"), 0], "finite"),
        (["a", 0, 0, 0], "numeric"),
        (5.0, r"shape"),
    ],
)
def test_bad_q_raises(arm: Arm, bad: object, match: str) -> None:
    for func in (fk, frames, jacobian, tcp_position):
        with pytest.raises(InputError, match=match):
            func(arm, bad)  # type: ignore[arg-type]


def test_tcp_acceleration_matches_pinocchio_and_finite_differences(
    odd_arm: Arm, rng: np.random.Generator
) -> None:
    import pinocchio as pin

    from conebot.model.kinematics import tcp_velocity_acceleration

    model = pin_model(odd_arm)
    data = model.createData()
    fid = model.getFrameId("tcp")
    for _ in range(30):
        q, qd, qdd = random_q(rng), rng.normal(size=4), rng.normal(size=4)
        v, a = tcp_velocity_acceleration(odd_arm, q, qd, qdd)
        pin.forwardKinematics(model, data, q, qd, qdd)
        pin.updateFramePlacements(model, data)
        ref = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(a, ref.linear, atol=1e-12)
        np.testing.assert_allclose(v, jacobian(odd_arm, q)[:3] @ qd, atol=1e-12)
        # along q(t) = q + qd·t + qdd·t²/2, p̈(0) by central differences
        h = 1e-4

        def p(
            t: float, q: np.ndarray = q, qd: np.ndarray = qd, qdd: np.ndarray = qdd
        ) -> np.ndarray:
            return tcp_position(odd_arm, q + qd * t + qdd * t * t / 2)

        np.testing.assert_allclose(a, (p(h) - 2 * p(0) + p(-h)) / h**2, atol=1e-6)


@pytest.mark.parametrize("shape", SHAPES)
def test_joint_origins_are_the_frames_translations(
    shape: tuple[int, ...], odd_arm: Arm, rng: np.random.Generator
) -> None:
    from conebot.model.kinematics import joint_origins

    q = random_q(rng, shape)
    np.testing.assert_allclose(
        joint_origins(odd_arm, q), frames(odd_arm, q)[..., :3, 3], atol=1e-14
    )
