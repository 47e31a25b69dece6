"""Closed-loop IK: error decay rates and the stability limits of the three integrators."""

from __future__ import annotations

import numpy as np
import pytest

from conebot import Arm, InputError, ik, link4_pitch
from conebot.ik.clik import largest_stable_gain_dt, track_line

P0 = np.array([1.2, 0.3, 1.1])
P1 = np.array([0.8, 0.9, 1.4])
OFFSET = np.array([0.02, -0.02, 0.03])  # start 3.9 cm off the path


@pytest.fixture
def q_start(arm: Arm) -> np.ndarray:
    return ik(arm, P0)[0].q[:3] + OFFSET


def test_explicit_euler_error_decays_at_the_linear_rate(arm: Arm, q_start: np.ndarray) -> None:
    # linearised: e⁺ = (1 − K·dt)·e; with K·dt = 0.5 the error halves each step at first
    run = track_line(
        arm, P0, P1, q_start, duration=0.5, gain=50.0, dt=0.01, scheme="explicit-euler"
    )
    ratios = run.error_m[1:4] / run.error_m[:3]
    np.testing.assert_allclose(ratios, 0.5, atol=0.05)
    assert run.stable and run.max_error_after_transient_m < 1e-3
    assert np.max(np.abs(link4_pitch(arm, run.q))) < 1e-12  # the cone stays level


def test_explicit_euler_stability_limit_is_kdt_2(arm: Arm, q_start: np.ndarray) -> None:
    assert (
        largest_stable_gain_dt(
            arm, P0, P1, q_start, scheme="explicit-euler", grid=(1.0, 1.8, 2.2, 3.0)
        )
        == 1.8
    )


@pytest.mark.parametrize("scheme", ["implicit-euler", "trapezoidal"])
def test_implicit_schemes_are_stable_beyond_kdt_2(
    arm: Arm, q_start: np.ndarray, scheme: str
) -> None:
    run = track_line(arm, P0, P1, q_start, duration=0.3, gain=500.0, dt=0.01, scheme=scheme)  # type: ignore[arg-type]
    assert run.stable
    assert run.error_m[-1] < 0.1 * run.error_m[0]


def test_trapezoidal_tracks_best(arm: Arm, q_start: np.ndarray) -> None:
    errs = {
        s: track_line(
            arm, P0, P1, q_start, duration=1.0, gain=100.0, dt=0.01, scheme=s
        ).max_error_after_transient_m  # type: ignore[arg-type]
        for s in ("explicit-euler", "implicit-euler", "trapezoidal")
    }
    assert errs["trapezoidal"] < 0.01 * min(errs["explicit-euler"], errs["implicit-euler"])


def test_bad_arguments(arm: Arm, q_start: np.ndarray) -> None:
    with pytest.raises(InputError, match="scheme must be one of"):
        track_line(arm, P0, P1, q_start, duration=1, gain=1, dt=0.1, scheme="rk4")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="dt must be finite and > 0"):
        track_line(arm, P0, P1, q_start, duration=1, gain=1, dt=0.0, scheme="trapezoidal")
