"""Piecewise-constant-jerk profiles evaluate to their integrals."""

from __future__ import annotations

import numpy as np
import pytest

from conebot.trajectory import evaluate, jerk_limited


def test_profile_evaluation_matches_integration() -> None:
    p = jerk_limited(1.3, 0.9, 2.0, 7.0)
    t = np.linspace(0, p.duration, 200001)
    pos, vel, acc, jerk = evaluate(p, t)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.gradient(pos, dt)[1:-1], vel[1:-1], atol=1e-6)
    np.testing.assert_allclose(np.gradient(vel, dt)[1:-1], acc[1:-1], atol=1e-4)
    assert pos[-1] == pytest.approx(1.3, abs=1e-12) and abs(vel[-1]) < 1e-12
    assert np.max(np.abs(jerk)) <= 7.0 + 1e-9
