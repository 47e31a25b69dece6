"""Standard-DH chains (conebot.model.dh) against the elementary transforms they stand for,
the planar two-link closed form and finite differences; errors name the bad field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot.errors import ConfigError, InputError
from conebot.model.dh import DHChain, DHRow, chain_fk, chain_frames, chain_jacobian


def _rot_z(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)


def _rot_x(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]], dtype=float)


def _trans(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def _reference_fk(chain: DHChain, q: np.ndarray) -> np.ndarray:
    """A_i = Rz(θ_i) · Tz(d_i) · Tx(a_i) · Rx(α_i), multiplied out one row at a time."""
    T = np.eye(4)
    for row, qi in zip(chain.rows, q, strict=True):
        theta = row.theta + (qi if row.kind == "revolute" else 0.0)
        d = row.d + (qi if row.kind == "prismatic" else 0.0)
        T = T @ _rot_z(theta) @ _trans(0, 0, d) @ _trans(row.a, 0, 0) @ _rot_x(row.alpha)
    return T


def _random_chain(rng: np.random.Generator, n: int) -> DHChain:
    kinds = ["revolute", "prismatic"]
    return DHChain(
        tuple(
            DHRow(
                a=float(rng.uniform(-0.5, 0.5)),
                alpha=float(rng.uniform(-3, 3)),
                d=float(rng.uniform(-0.5, 0.5)),
                theta=float(rng.uniform(-3, 3)),
                kind=kinds[int(rng.integers(2))],
            )  # type: ignore[arg-type]
            for _ in range(n)
        )
    )


@pytest.mark.parametrize("seed", range(5))
def test_the_pose_is_the_product_of_the_elementary_transforms(seed: int) -> None:
    rng = np.random.default_rng(seed)
    chain = _random_chain(rng, 5)
    for q in rng.uniform(-2, 2, (20, 5)):
        np.testing.assert_allclose(chain_fk(chain, q), _reference_fk(chain, q), atol=1e-12)


def test_a_planar_two_link_arm_is_its_closed_form() -> None:
    a1, a2 = 0.3, 0.2
    chain = DHChain((DHRow(a1, 0.0, 0.0, 0.0), DHRow(a2, 0.0, 0.0, 0.0)))
    for q1, q2 in [(0.0, 0.0), (0.4, -1.1), (math.pi / 2, math.pi / 2), (-2.5, 3.0)]:
        T = chain_fk(chain, [q1, q2])
        x = a1 * math.cos(q1) + a2 * math.cos(q1 + q2)
        y = a1 * math.sin(q1) + a2 * math.sin(q1 + q2)
        np.testing.assert_allclose(T[:3, 3], [x, y, 0.0], atol=1e-15)
        np.testing.assert_allclose(T[:2, 0], [math.cos(q1 + q2), math.sin(q1 + q2)], atol=1e-15)


def test_the_frames_start_at_the_base_and_a_batch_is_a_loop() -> None:
    rng = np.random.default_rng(7)
    chain = _random_chain(rng, 4)
    for shape in [(), (6,), (2, 3)]:
        q = rng.uniform(-2, 2, (*shape, 4))
        F = chain_frames(chain, q)
        assert F.shape == (*shape, 5, 4, 4)
        flat = q.reshape(-1, 4)
        loop = np.array([chain_frames(chain, qi) for qi in flat]).reshape(F.shape)
        np.testing.assert_array_equal(F, loop)
        assert np.all(F[..., 0, :, :] == np.eye(4))


@pytest.mark.parametrize("seed", range(4))
def test_the_jacobian_is_the_finite_difference_of_the_pose(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    chain = _random_chain(rng, 4)
    q = rng.uniform(-2, 2, 4)
    J = chain_jacobian(chain, q)
    h = 1e-6
    T0 = chain_fk(chain, q)
    for i in range(4):
        dq = np.zeros(4)
        dq[i] = h
        Tp, Tm = chain_fk(chain, q + dq), chain_fk(chain, q - dq)
        np.testing.assert_allclose(J[:3, i], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-8)
        W = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T  # skew(ω)
        np.testing.assert_allclose(J[3:, i], [W[2, 1], W[0, 2], W[1, 0]], atol=1e-8)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"kind": "spherical"}, r"DHRow\.kind must be 'revolute' or 'prismatic', got 'spherical'"),
        ({"a": math.nan}, r"DHRow\.a must be finite, got nan"),
        ({"theta": math.inf}, r"DHRow\.theta must be finite, got inf"),
    ],
)
def test_a_bad_row_is_refused_naming_the_field(kw: dict[str, object], match: str) -> None:
    fields: dict[str, object] = {"a": 0.1, "alpha": 0.0, "d": 0.0, "theta": 0.0, **kw}
    with pytest.raises(ConfigError, match=match):
        DHRow(**fields)  # type: ignore[arg-type]


def test_joint_values_of_the_wrong_length_are_refused() -> None:
    chain = DHChain((DHRow(0.1, 0.0, 0.0, 0.0),) * 3)
    with pytest.raises(InputError, match="q"):
        chain_fk(chain, [0.0, 0.0])
