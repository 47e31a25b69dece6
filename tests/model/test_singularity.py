"""Singularities, corrected: the task determinant in closed form, the margin in metres."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot import (
    Arm,
    InputError,
    jacobian,
    level_configuration,
    singular_distances,
    singularity_margin,
    singularity_report,
    task_det_closed_form,
    task_jacobian,
    tcp_position,
)


@pytest.mark.parametrize("fixture", ["arm", "odd_arm"])
def test_task_det_closed_form_on_random_configurations(
    fixture: str, request: pytest.FixtureRequest, rng: np.random.Generator
) -> None:
    a: Arm = request.getfixturevalue(fixture)
    qt = rng.uniform(-math.pi, math.pi, (2000, 3))
    det = np.linalg.det(task_jacobian(a, qt))
    np.testing.assert_allclose(det, task_det_closed_form(a, qt), atol=1e-12)
    # and r is the TCP's signed radial coordinate along (cos q1, sin q1)
    p = tcp_position(a, level_configuration(a, qt))
    r = p[:, 0] * np.cos(qt[:, 0]) + p[:, 1] * np.sin(qt[:, 0])
    det_from_fk = -r * a.a2 * a.a3 * np.sin(qt[:, 2] - np.pi / 2 - a.gamma)
    np.testing.assert_allclose(det, det_from_fk, atol=1e-12)


def test_real_arm_has_rank_4_except_at_the_elbow(odd_arm: Arm, rng: np.random.Generator) -> None:
    q = rng.uniform(-math.pi, math.pi, (3000, 4))
    ranks = np.linalg.matrix_rank(jacobian(odd_arm, q))
    assert np.all(ranks == 4)  # random configurations are never singular
    for e in (0.0, math.pi):  # elbow stretched, folded
        q_s = q[:100].copy()
        q_s[:, 2] = e + math.pi / 2 + odd_arm.gamma
        assert np.all(np.linalg.matrix_rank(jacobian(odd_arm, q_s)) == 3)


def test_base_axis_keeps_6x4_rank_but_kills_task(odd_arm: Arm) -> None:
    # find q2 with the level TCP on the base axis: r = -a2 sin q2 + a3 cos(q2+q3-γ) + a4 = 0
    from scipy.optimize import brentq

    q3 = 0.3 + math.pi / 2 + odd_arm.gamma  # elbow bent 0.3 rad

    def r(q2: float) -> float:
        return (
            -odd_arm.a2 * math.sin(q2) + odd_arm.a3 * math.cos(q2 + q3 - odd_arm.gamma) + odd_arm.a4
        )

    q2 = brentq(r, 0.0, 2.5)
    q = level_configuration(odd_arm, [0.4, q2, q3])
    rep = singularity_report(odd_arm, q)
    assert rep.classification == "base-axis"
    assert rep.rank == 4
    assert abs(rep.task_det) < 1e-12
    assert rep.margin_m < 1e-12


@pytest.mark.parametrize(
    ("elbow", "expected"),
    [(0.0, "elbow-stretched"), (math.pi, "elbow-folded"), (-math.pi, "elbow-folded")],
)
def test_classification_at_the_elbow(arm: Arm, elbow: float, expected: str) -> None:
    rep = singularity_report(arm, [0.3, 0.2, elbow + math.pi / 2 + arm.gamma, 0.0])
    assert rep.classification == expected
    assert rep.rank == 3
    assert rep.margin_m < 1e-12
    assert math.isinf(rep.condition_number)


def test_margin_is_a_distance_in_metres(arm: Arm) -> None:
    # home (level): TCP at r = a3 cos γ + a4; wrist 0.765 m from joint 2, stretched circle 2 m
    rep = singularity_report(arm, level_configuration(arm, [0, 0, 0]))
    np.testing.assert_allclose(rep.radial_m, math.cos(math.pi / 4) + 1)
    rho_w = math.dist((0, 0), (math.cos(math.pi / 4), 1 - math.sin(math.pi / 4)))
    np.testing.assert_allclose(rep.distances_m, [1 + math.cos(math.pi / 4), 2 - rho_w, rho_w])
    assert rep.margin_m == pytest.approx(rho_w)
    assert rep.classification == "none"


def test_elbow_distances_are_accurate_near_the_fold(odd_arm: Arm) -> None:
    # cancellation-free forms: 1e-9 rad from the fold still gives a correct tiny distance
    e = math.pi - 1e-9
    d = singular_distances(odd_arm, [0, 0.1, e + math.pi / 2 + odd_arm.gamma])
    a2, a3 = odd_arm.a2, odd_arm.a3
    exact = 4 * a2 * a3 * math.cos(e / 2) ** 2 / (2 * abs(a2 - a3))  # ρ ≈ |a2 − a3|
    assert d[2] == pytest.approx(exact, rel=1e-6)


def test_margin_batch_equals_loop(odd_arm: Arm, rng: np.random.Generator) -> None:
    qt = rng.uniform(-3, 3, (4, 6, 3))
    m = singularity_margin(odd_arm, qt)
    loop = [
        singularity_report(odd_arm, level_configuration(odd_arm, x)).margin_m
        for x in qt.reshape(-1, 3)
    ]
    np.testing.assert_allclose(m.ravel(), loop, atol=1e-15)


def test_singularity_report_rejects_batches(arm: Arm) -> None:
    with pytest.raises(InputError, match="shape"):
        singularity_report(arm, np.zeros((2, 4)))


def test_elbow_distances_are_accurate_near_the_stretch(odd_arm: Arm) -> None:
    e = 1e-9
    d = singular_distances(odd_arm, [0, 0.1, e + math.pi / 2 + odd_arm.gamma])
    a2, a3 = odd_arm.a2, odd_arm.a3
    assert d[1] == pytest.approx(4 * a2 * a3 * math.sin(e / 2) ** 2 / (2 * (a2 + a3)), rel=1e-6)
