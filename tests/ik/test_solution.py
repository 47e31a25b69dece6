"""The FK-verified IK result (conebot.ik.solution): TCP and pitch from plain floats equal
conebot.fk, the residuals are measured against the target, ``converged`` is never claimed
outside the tolerance, and the limits are checked joint by joint."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot import fk, load_cell
from conebot.ik.solution import tcp_and_pitch, verified, within_limits

ARM = load_cell("compact").arm


@pytest.mark.parametrize("seed", range(3))
def test_tcp_and_pitch_are_fk_s(seed: int) -> None:
    rng = np.random.default_rng(seed)
    for q in rng.uniform(-3.0, 3.0, (50, 4)):
        T = fk(ARM, q)
        x, y, z, pitch = tcp_and_pitch(ARM, *q.tolist())
        np.testing.assert_allclose([x, y, z], T[:3, 3], atol=1e-12)
        # link 4's pitch: the elevation of frame 4's x axis in the arm's vertical plane
        ax = T[:3, 0]
        want = math.atan2(ax[2], ax[0] * math.cos(q[0]) + ax[1] * math.sin(q[0]))
        assert math.remainder(pitch - want, 2 * math.pi) == pytest.approx(0.0, abs=1e-12)


def test_a_solution_at_its_own_fk_converges_and_a_miss_says_its_residual() -> None:
    q = [0.3, -0.4, 0.9, -0.5]
    x, y, z, pitch = tcp_and_pitch(ARM, *q)
    level = [q[0], q[1], q[2], q[3] - pitch]  # q4 levels link 4
    p = tcp_and_pitch(ARM, *level)[:3]
    good = verified(ARM, level, p, "test", tol=1e-9, iterations=3, time_s=0.5)
    assert good.converged and good.note == "" and good.iterations == 3 and good.time_s == 0.5
    assert good.position_error_m < 1e-12 and good.pitch_error_rad < 1e-12
    assert not good.q.flags.writeable
    off = (p[0] + 3e-3, p[1], p[2] - 4e-3)  # 5 mm away
    miss = verified(ARM, level, off, "test", tol=1e-3)
    assert not miss.converged and miss.position_error_m == pytest.approx(5e-3, rel=1e-9)
    assert miss.note == "did not converge: residual 0.005 m, pitch 0 rad"
    tilted = verified(ARM, q, (x, y, z), "test", tol=1e-6, note="given")
    assert not tilted.converged and tilted.note == "given"
    assert tilted.pitch_error_rad == pytest.approx(abs(math.remainder(pitch, 2 * math.pi)))


def test_within_limits_checks_every_joint_inclusively() -> None:
    lo, hi = ARM.limits.position_min, ARM.limits.position_max
    assert within_limits(ARM, list(lo)) and within_limits(ARM, list(hi))
    for j in range(4):
        q = [0.0] * 4
        q[j] = hi[j] + 1e-9
        assert not within_limits(ARM, q)
        q[j] = lo[j] - 1e-9
        assert not within_limits(ARM, q)
