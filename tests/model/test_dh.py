"""Generic standard-DH chains."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot import ConfigError, DHChain, DHRow, chain_fk, chain_jacobian


def test_prismatic_row_matches_hand_computation() -> None:
    # Cartesian-like chain: revolute about z, then prismatic along the new z
    chain = DHChain(
        (
            DHRow(a=0.5, alpha=-math.pi / 2, d=0.2, theta=0.0),
            DHRow(a=0.0, alpha=0.0, d=0.1, theta=0.0, kind="prismatic"),
        )
    )
    q = np.array([math.pi / 2, 0.3])
    T = chain_fk(chain, q)
    # frame 1 origin (0, 0.5, 0.2); its z axis after Rx(-90°) is rotated: z1 = Rz(90°)·(0, 1, 0)
    z1 = np.array([-1.0, 0.0, 0.0])
    np.testing.assert_allclose(T[:3, 3], np.array([0, 0.5, 0.2]) + 0.4 * z1, atol=1e-12)
    J = chain_jacobian(chain, q)
    np.testing.assert_allclose(J[:3, 1], z1, atol=1e-12)
    np.testing.assert_allclose(J[3:, 1], 0, atol=1e-12)
    h = 1e-7
    fd = (chain_fk(chain, q + [h, 0])[:3, 3] - chain_fk(chain, q - [h, 0])[:3, 3]) / (2 * h)
    np.testing.assert_allclose(J[:3, 0], fd, atol=1e-7)


def test_bad_rows_rejected() -> None:
    with pytest.raises(ConfigError, match="kind"):
        DHRow(a=0, alpha=0, d=0, theta=0, kind="spherical")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="finite"):
        DHRow(a=float("nan"), alpha=0, d=0, theta=0)
