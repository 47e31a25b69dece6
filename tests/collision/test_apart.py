"""The proof that a pair never touches: its ingredients (which joints, how fast) hold on random
configurations, its bound is below every sampled distance and matches a closed-form minimum,
its witnesses touch, and it gives up instead of guessing."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

from conebot import InputError
from conebot.collision.apart import (
    BOUND_GAP,
    lever_arms,
    pair_distance,
    pair_joints,
    prove_apart,
)
from conebot.collision.pairs import SHAPES
from conebot.config import load_cell
from conebot.model.cell import Cell
from conebot.model.kinematics import joint_origins
from conebot.model.shapes import Box

CELLS = ("compact", "counter", "default")
N_SAMPLES = 20_000


@functools.cache
def cell(name: str) -> Cell:
    return load_cell(name)


def _pairs(c: Cell) -> list[tuple[str, str]]:
    fixtures = [b.name for b in c.geometry.boxes] + (["floor"] if c.geometry.floor else [])
    self_pairs = [(a, b) for i, a in enumerate(SHAPES) for b in SHAPES[i + 1 :]]
    return self_pairs + [(s, f) for s in SHAPES for f in fixtures]


def _uniform(c: Cell, rng: np.random.Generator, n: int) -> np.ndarray:
    lim = c.arm.limits
    out: np.ndarray = rng.uniform(lim.position_min, lim.position_max, (n, 4))
    return out


@pytest.mark.parametrize("name", CELLS)
def test_a_distance_does_not_change_with_the_joints_the_pair_does_not_depend_on(
    name: str, rng: np.random.Generator
) -> None:
    c = cell(name)
    q = _uniform(c, rng, 500)
    for shape, other in _pairs(c):
        keep = np.array(pair_joints(shape, other), dtype=int) - 1
        moved = _uniform(c, rng, len(q))
        moved[:, keep] = q[:, keep]
        d = pair_distance(c, shape, other)
        np.testing.assert_allclose(d(moved), d(q), atol=1e-12, err_msg=f"{shape}–{other}")


@pytest.mark.parametrize("name", CELLS)
def test_no_frame_origin_moves_faster_than_its_lever_arm(
    name: str, rng: np.random.Generator
) -> None:
    """|∂o_e/∂q_J| (central differences) ≤ λ_J of the shape whose far end is origin e."""
    c = cell(name)
    q = _uniform(c, rng, 2000)
    h = 1e-6
    for J in range(4):
        step = np.zeros(4)
        step[J] = h
        speed = np.linalg.norm(
            joint_origins(c.arm, q + step) - joint_origins(c.arm, q - step), axis=-1
        ) / (2 * h)
        for e, shape in ((2, "link2"), (3, "link3"), (4, "link4"), (4, "cone")):
            lam = lever_arms(c, shape)[J]
            assert np.max(speed[:, e]) <= lam + 1e-6, (shape, J + 1)
            if lam > 0:  # the bound is reached (the chain stretched out): it is not loose
                assert np.max(speed[:, e]) >= 0.95 * lam, (shape, J + 1)
        assert np.max(speed[:, :2]) <= 1e-6  # link 1's ends never move


@pytest.mark.parametrize("name", CELLS)
def test_a_proven_bound_is_below_every_sampled_distance_and_witnesses_touch(
    name: str, rng: np.random.Generator
) -> None:
    c = cell(name)
    q = _uniform(c, rng, N_SAMPLES)
    lim = c.arm.limits
    seen = set()
    for shape, other in _pairs(c):
        proof = prove_apart(c, shape, other)
        seen.add(proof.verdict)
        d = pair_distance(c, shape, other)
        assert proof.closest_m == pytest.approx(float(d(proof.closest_q[None])[0]), abs=1e-15)
        assert np.all(proof.closest_q >= lim.position_min)
        assert np.all(proof.closest_q <= lim.position_max)
        if proof.verdict == "apart":
            assert 0 < proof.lower_bound_m <= float(np.min(d(q)))
            assert proof.lower_bound_m <= proof.closest_m
        else:
            assert proof.verdict == "touches" and proof.closest_m <= 0
            assert proof.lower_bound_m == -np.inf
    assert "touches" in seen


def test_the_bound_matches_the_closed_form_minimum_of_link_2_and_the_dispenser() -> None:
    """Link 2 (from the shoulder, length a2, radius r2) reaches at most a2 + r2 from the base
    axis horizontally; the dispenser's near face is at x = 0.44 m and wider than that reach, so
    the minimum is 0.44 − (0.30 + 0.035) = 0.105 m (link 2 level, pointing at it)."""
    c = cell("compact")
    box = next(b for b in c.geometry.boxes if b.name == "dispenser")
    exact = (box.center[0] - box.half[0]) - (c.arm.a2 + c.geometry.link_radius[1])
    assert exact == pytest.approx(0.105)
    proof = prove_apart(c, "link2", "dispenser")
    assert proof.verdict == "apart" and proof.joints == (1, 2)
    assert (1 - BOUND_GAP) * exact <= proof.lower_bound_m <= exact
    assert exact <= proof.closest_m <= exact + 1e-3


def test_a_box_moved_into_reach_is_touched_and_the_budget_is_honoured() -> None:
    c = cell("compact")  # the dispenser's near face at x = 0.30 m, within link 2's 0.335 m
    near = Box("dispenser", np.array([0.36, 0.0, 0.40]), np.array([0.06, 0.3, 0.2]), np.eye(3))
    moved = dataclasses.replace(c, geometry=dataclasses.replace(c.geometry, boxes=(near,)))
    proof = prove_apart(moved, "link2", "dispenser")
    assert proof.verdict == "touches"
    assert float(pair_distance(moved, "link2", "dispenser")(proof.closest_q[None])[0]) <= 0
    starved = prove_apart(c, "link2", "dispenser", max_evaluations=1)
    assert starved.verdict == "unknown" and starved.lower_bound_m == -np.inf
    assert prove_apart(c, "link1", "wall").joints == ()  # a constant distance: one evaluation


def test_bad_pairs_and_budgets_are_refused() -> None:
    c = cell("compact")
    with pytest.raises(InputError, match=r"pair = \('link2', 'sink'\) is invalid"):
        prove_apart(c, "link2", "sink")
    with pytest.raises(InputError, match="pair"):
        prove_apart(c, "wall", "link2")
    with pytest.raises(InputError, match="pair"):
        pair_distance(c, "cone", "cone")
    with pytest.raises(InputError, match="max_evaluations = 0 is invalid"):
        prove_apart(c, "link2", "wall", max_evaluations=0)
