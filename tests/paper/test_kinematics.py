"""The paper's kinematic models: its 'always singular' table and its numerical-IK run."""

from __future__ import annotations

import numpy as np
import pytest

from conebot import (
    chain_jacobian,
)
from conebot.paper import paper_results_chain, reproduce_paper_numeric_ik

# Printed in the paper's Results section (6×4, 4 decimals) and its singular values
PAPER_J = np.array(
    [
        [-0.5427, -0.5427, 0.4573, -0.3907],
        [1.4504, 1.4504, 1.4504, 0.9205],
        [0, 0, 0, 0],
        [0, 0, 0, 0],
        [0, 0, 0, 0],
        [1, 1, 1, 1],
    ]
)


PAPER_SV = np.array([3.3671, 0.8373, 0.2658, 0.0])


def test_paper_results_jacobian_reproduced_exactly() -> None:
    q = np.radians([45, 45, 32, 81])
    J = chain_jacobian(paper_results_chain(), q)
    np.testing.assert_allclose(J, PAPER_J, atol=5e-5)
    sv = np.linalg.svd(J, compute_uv=False)
    np.testing.assert_allclose(sv, PAPER_SV, atol=5e-5)
    assert np.linalg.matrix_rank(J) == 3


def test_paper_table_is_always_singular(rng: np.random.Generator) -> None:
    J = chain_jacobian(paper_results_chain(), rng.uniform(-3, 3, (500, 4)))
    assert np.all(np.linalg.matrix_rank(J) <= 3)


def test_paper_printed_run_is_reproduced_on_its_own_models() -> None:
    run = reproduce_paper_numeric_ik()
    np.testing.assert_allclose(run.q_loop, [0.7646, 0.7646, 0.1528, -1.1213], atol=5e-5)
    assert run.best_error_m == pytest.approx(0.4005, abs=5e-5)
    assert run.q_final[3] == pytest.approx(-0.1320, abs=5e-5)
    np.testing.assert_allclose(run.tcp_final_paper_model, [0.3470, 1.5148, 1.0234], atol=5e-5)
