"""The planar kernel: the level relation, half-angle sin/cos, angle wrapping."""

from __future__ import annotations

import math

import numpy as np

from conebot import (
    Arm,
    fk,
    level_configuration,
    level_q4,
    link4_pitch,
)


def test_level_relation_keeps_link4_level(odd_arm: Arm, rng: np.random.Generator) -> None:
    qt = rng.uniform(-3, 3, (1000, 3))
    q = level_configuration(odd_arm, qt)
    np.testing.assert_allclose(q[:, 3], level_q4(odd_arm, qt[:, 1], qt[:, 2]))
    x4 = fk(odd_arm, q)[:, :3, 0]
    assert np.max(np.abs(x4[:, 2])) < 1e-12  # x4 has no vertical component
    assert np.max(np.abs(link4_pitch(odd_arm, q))) < 1e-12


def test_paper_level_formula_is_wrong_for_other_gamma(odd_arm: Arm) -> None:
    # paper error 1: q4 = π/2 − γ − q2 − q3 only works for γ = π/4
    q2, q3 = 0.2, 0.4
    paper_q4 = math.pi / 2 - odd_arm.gamma - q2 - q3
    assert abs(float(link4_pitch(odd_arm, [0, q2, q3, paper_q4]))) > 0.5
    assert abs(float(link4_pitch(odd_arm, [0, q2, q3, level_q4(odd_arm, q2, q3)]))) < 1e-15


def test_half_angle_sincos_is_accurate() -> None:
    from conebot.model.planar import sincos

    x = np.concatenate(
        [np.linspace(-20, 20, 200001), [np.pi, -np.pi, np.pi / 2, 0.0, 1e-300, 3 * np.pi]]
    )
    c, s = sincos(x)
    np.testing.assert_allclose(c, np.cos(x), rtol=0, atol=4e-16)
    np.testing.assert_allclose(s, np.sin(x), rtol=0, atol=4e-16)


def test_wrap_angle_range_and_equivalence(rng: np.random.Generator) -> None:
    from conebot import wrap_angle

    x = np.concatenate([rng.uniform(-50, 50, 100000), [np.pi, -np.pi, 3 * np.pi, 0.0, -1e-300]])
    w = wrap_angle(x)
    assert np.all((w > -np.pi) & (w <= np.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(x), atol=1e-13)
    np.testing.assert_allclose(np.sin(w), np.sin(x), atol=1e-13)
    assert wrap_angle(-np.pi) == np.pi and wrap_angle(np.pi) == np.pi


def test_the_kernel_gives_the_same_numbers_on_floats_and_arrays(
    odd_arm: Arm, rng: np.random.Generator
) -> None:
    from conebot.model.planar import cos_sin, cos_sin_scalar, tail_sums

    q = rng.uniform(-3, 3, (50, 4))
    batch = tail_sums(odd_arm, *cos_sin(odd_arm, q)[2:])
    for k in range(0, 50, 7):
        single = tail_sums(odd_arm, *cos_sin_scalar(odd_arm, *q[k].tolist())[2:])
        np.testing.assert_allclose([b[k] for b in batch], single, atol=1e-14)
    from conebot.model.planar import wrap_angle

    assert wrap_angle(3 * np.pi / 2) == -np.pi / 2
    assert isinstance(wrap_angle(7.0), float) and not isinstance(wrap_angle([7.0]), float)
