"""The symbolic derivation equals the numeric kinematics."""

from __future__ import annotations

import numpy as np

from conebot import Arm, fk, jacobian
from conebot.model.symbolic import GAMMA, Q, derive, fk_symbolic, jacobian_symbolic


def test_symbolic_equals_numeric(odd_arm: Arm, rng: np.random.Generator) -> None:
    q = rng.uniform(-np.pi, np.pi, (300, 4))
    np.testing.assert_allclose(fk_symbolic(odd_arm, q), fk(odd_arm, q), atol=1e-12)
    np.testing.assert_allclose(jacobian_symbolic(odd_arm, q), jacobian(odd_arm, q), atol=1e-12)


def test_symbolic_is_simplified_and_printable() -> None:
    sk = derive()
    assert sk.T04.shape == (4, 4) and sk.J.shape == (6, 4)
    assert sk.T04.free_symbols >= {Q[0], Q[1], Q[2], Q[3], GAMMA}
    # angular rows are the joint axes: z0 = (0,0,1), z1..z3 = (sin q1, -cos q1, 0)
    assert list(sk.J[3:, 0]) == [0, 0, 1]
    assert str(sk.J[5, 1]) == "0"
    assert "sin(q1)**2" not in sk.text("J")  # Pythagoras removed
    assert sk.latex("J").startswith("\\left[\\begin{matrix}")
    assert "T04[3,4] = " in sk.text("T04")
