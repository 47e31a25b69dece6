"""The compiled kernels see one argument layout each: no recompilation in the middle of a run."""

from __future__ import annotations

import numpy as np
import pytest

from conebot import ik, ik_batch, ik_numeric, ik_numeric_batch, seed_arm
from conebot.config import load_cell
from conebot.ik.closed_form_batch import _ik_finish, _ik_prepare
from conebot.ik.numeric import _lm
from conebot.model._jit import c_array
from conebot.model.separation import _separations
from conebot.safety.ssm import separations
from tests.helpers import JIT


@pytest.mark.skipif(not JIT, reason="NUMBA_DISABLE_JIT: nothing is compiled, no signatures")
def test_readonly_and_strided_inputs_do_not_compile_again() -> None:
    arm = seed_arm()
    cell = load_cell("default")
    q = ik(arm, [0.5, 0.2, 1.3])[0].q  # read-only
    assert not q.flags.writeable
    P = np.random.default_rng(0).uniform(-1, 1, (20_000, 6))[:, ::2]  # strided
    P.flags.writeable = False
    centers = np.zeros((6, 3))[::2]
    for _ in range(2):
        ik_numeric(arm, [0.5, 0.2, 1.3], q)
        ik_numeric_batch(arm, P[:50], q)
        ik_batch(arm, P)  # two chunk lengths
        ik_batch(arm, P[:3])
        separations(cell, q, centers, np.zeros(3))
        separations(cell, np.zeros(4), np.ones((2, 3)), np.ones(2))
    for k in (_lm, _ik_prepare, _ik_finish, _separations):
        assert len(k.dispatcher().signatures) == 1, k.__name__  # type: ignore[attr-defined]


def test_c_array_copies_only_when_it_must() -> None:
    a = np.zeros((4, 3))
    assert c_array(a) is a
    assert c_array(a[:, :2]).flags.c_contiguous
    a.flags.writeable = False
    b = c_array(a)
    assert b is not a and b.flags.writeable
    np.testing.assert_array_equal(b, a)
