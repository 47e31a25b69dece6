"""Pairs of shapes that can never touch anywhere within the joint limits: a proof.

A robot description for other tools (MoveIt's SRDF) may switch off the collision check of a
pair that can never touch; conebot proves it, pair by pair, by **branch and bound over the
joint box** ``[position_min, position_max]`` of the joints the pair depends on: over a sub-box
with centre q_c and half-widths h, ``d(q) ≥ d(q_c) − Σ_J λ_J·h_J`` (λ_J the largest distance of
a shape's core from joint J's axis). Sub-boxes are halved until every one is proven (the pair
is **apart**, with a proven lower bound on its distance), a centre has ``d ≤ 0`` (it
**touches**, that configuration its witness), or :data:`MAX_EVALUATIONS` distances were spent
(**unknown**). Which joints a pair depends on, why λ_J bounds the motion, and the round-off
the slack covers are written out in the guide (``docs/ros.md``, "How a pair is proven apart").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.pairs import SHAPES
from conebot.errors import InputError
from conebot.model.cell import Cell
from conebot.model.distance import capsule_box_distance, closest_segment_segment
from conebot.model.kinematics import joint_origins

PROOF_SLACK_M = 1e-9
"""A sub-box counts as proven only where its lower bound exceeds this [m] (round-off)."""
BOUND_GAP = 0.1
"""A proof keeps halving sub-boxes until its lower bound is within this fraction of the
smallest distance seen (so the true minimum lies between the two), budget permitting."""
MAX_EVALUATIONS = 400_000
"""Distances one proof may evaluate before it gives up (verdict ``unknown``)."""
VERDICTS = ("apart", "touches", "unknown")


@dataclass(frozen=True, slots=True)
class ApartProof:
    """What the branch and bound established about one pair.

    Attributes:
        shape: The robot shape (one of :data:`~conebot.collision.pairs.SHAPES`).
        other: Another shape, a box's name or ``"floor"``.
        joints: The joints (1-based) the pair's distance depends on.
        verdict: ``"apart"`` (never touches: proven), ``"touches"`` (a configuration within
            the limits where it does) or ``"unknown"`` (neither within the budget).
        lower_bound_m: For ``apart``, a proven lower bound on the distance over the whole
            joint box [m], > 0; otherwise −inf.
        closest_m: The smallest distance evaluated [m] (an upper bound on the true minimum).
        closest_q: A configuration (4,) [rad] within the limits where ``closest_m`` is reached
            (the witness of ``touches``).
        evaluations: Distances evaluated (sub-boxes).
    """

    shape: str
    other: str
    joints: tuple[int, ...]
    verdict: str
    lower_bound_m: float
    closest_m: float
    closest_q: FloatArray
    evaluations: int


def _rank(name: str) -> int:
    """The last joint (1-based) that moves a robot shape; 0 for a fixture."""
    return SHAPES.index(name) + 1 if name in SHAPES[:4] else (4 if name == "cone" else 0)


def _core(cell: Cell, name: str, o: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    """The shape's core segment (ends (n, 3) each, equal for the cone) and its radius [m]."""
    g = cell.geometry
    if name == "cone":
        return o[:, 4], o[:, 4], g.cone_radius
    i = SHAPES.index(name)
    return o[:, i], o[:, i + 1], g.link_radius[i]


def pair_distance(cell: Cell, shape: str, other: str) -> Callable[[FloatArray], FloatArray]:
    """The signed distance of a pair as a function of configurations q (n, 4) [rad] -> (n,) [m].

    Args:
        cell: The cell.
        shape: A robot shape (``link1`` … ``link4``, ``cone``).
        other: Another robot shape, one of the cell's boxes, or ``"floor"``.

    Returns:
        The distance function (conebot's kernels; the floor a half-space).

    Raises:
        InputError: An unknown shape or fixture, or a pair of a shape with itself.

    Example:
        >>> from conebot.config import load_cell
        >>> d = pair_distance(load_cell("compact"), "link2", "dispenser")
        >>> float(d(np.zeros((1, 4)))[0]) > 0
        True
    """
    g = cell.geometry
    boxes = {b.name: b for b in g.boxes}
    others = [*SHAPES, *boxes, *(["floor"] if g.floor is not None else [])]
    if shape not in SHAPES or other not in others or other == shape:
        allowed = f"a shape of {', '.join(SHAPES)} and another of {', '.join(others)}"
        raise InputError.invalid("pair", (shape, other), allowed, f"cell '{cell.name}'")
    arm, plane = cell.arm, g.floor

    def distance(q: FloatArray) -> FloatArray:
        o = joint_origins(arm, q)
        a, b, r = _core(cell, shape, o)
        if other in SHAPES:
            a2, b2, r2 = _core(cell, other, o)
            c1, c2 = closest_segment_segment(a, b, a2, b2)
            out: FloatArray = np.linalg.norm(c2 - c1, axis=-1) - r - r2
        elif other == "floor" and plane is not None:
            out = np.minimum(a @ plane.normal, b @ plane.normal) - plane.offset - r
        else:
            out = capsule_box_distance(a, b, np.full(len(a), r), boxes[other])
        return out

    return distance


def pair_joints(shape: str, other: str) -> tuple[int, ...]:
    """The joints (1-based) a pair's distance depends on (see the module docstring).

    Example:
        >>> pair_joints("link1", "link3"), pair_joints("cone", "wall")
        ((2, 3), (1, 2, 3, 4))
    """
    lo, hi = sorted((_rank(shape), _rank(other)))
    return tuple(range(lo + 1, hi + 1)) if hi > 1 else ()  # link 1 turns on its own axis


def lever_arms(cell: Cell, shape: str) -> FloatArray:
    """λ_J (4,) [m]: how far from joint J's axis the core of a robot shape can be.

    Origin e (link i's far end is origin i, the cone's centre origin 4) is at most
    a_max(J,2) + … + a_e from axis J; 0 for the joints that do not move the shape.
    """
    arm = cell.arm
    a = {2: arm.a2, 3: arm.a3, 4: arm.a4}
    e = _rank(shape)
    return np.array(
        [sum(a[m] for m in range(max(J, 2), e + 1)) if J <= e else 0.0 for J in range(1, 5)]
    )


def prove_apart(
    cell: Cell, shape: str, other: str, *, max_evaluations: int = MAX_EVALUATIONS
) -> ApartProof:
    """Prove that a pair never touches within the joint limits, or find where it does.

    Args:
        cell: The cell (its arm's position limits are the joint box).
        shape: A robot shape (``link1`` … ``link4``, ``cone``).
        other: Another robot shape, a box's name or ``"floor"``.
        max_evaluations: Budget of distance evaluations, ≥ 1.

    Returns:
        The :class:`ApartProof`: ``apart`` with a proven lower bound, ``touches`` with a
        witness, or ``unknown``.

    Raises:
        InputError: A bad pair (see :func:`pair_distance`) or budget.

    Example:
        >>> from conebot.config import load_cell
        >>> p = prove_apart(load_cell("compact"), "link2", "dispenser")
        >>> p.verdict, p.joints, round(p.lower_bound_m, 3) > 0
        ('apart', (1, 2), True)
    """
    whole = isinstance(max_evaluations, int) and not isinstance(max_evaluations, bool)
    if not (whole and max_evaluations >= 1):
        raise InputError.invalid("max_evaluations", max_evaluations, "an integer ≥ 1", "argument")
    distance = pair_distance(cell, shape, other)
    distal = other if _rank(other) > _rank(shape) else shape  # its levers move the pair
    joints = pair_joints(shape, other)
    idx = np.array(joints, dtype=int) - 1
    lim = cell.arm.limits
    lo, hi = np.array(lim.position_min), np.array(lim.position_max)
    lever = lever_arms(cell, distal)[idx]
    base = (lo + hi) / 2  # the joints the pair does not depend on stay here
    centre = base[idx][None, :]
    half = ((hi - lo) / 2)[idx][None, :]
    bounds, best, best_q, spent = [np.inf], np.inf, base.copy(), 0
    verdict = "unknown"
    while True:
        q = np.repeat(base[None, :], len(centre), axis=0)
        q[:, idx] = centre
        d = distance(q)
        spent += len(d)
        k = int(np.argmin(d))
        if d[k] < best:
            best, best_q = float(d[k]), q[k].copy()
        if best <= 0.0:
            verdict = "touches"
            break
        lb = d - half @ lever
        # proven, and close enough to the smallest distance seen to be worth reporting
        done = (lb > PROOF_SLACK_M) & (lb >= (1.0 - BOUND_GAP) * best)
        bounds.append(float(np.min(lb[done], initial=np.inf)))
        centre, half, lb = centre[~done], half[~done], lb[~done]
        if not len(centre) or (
            np.all(lb > PROOF_SLACK_M)
            and (not len(joints) or spent + 2 * len(centre) > max_evaluations)
        ):
            verdict = "apart"  # every sub-box proven (the last ones with a looser bound)
            bounds.append(float(np.min(lb, initial=np.inf)))
            break
        if not len(joints) or spent + 2 * len(centre) > max_evaluations:
            break
        axis = np.argmax(half * lever, axis=1)
        rows = np.arange(len(centre))
        half = half.copy()
        half[rows, axis] /= 2
        step = np.zeros_like(half)
        step[rows, axis] = half[rows, axis]
        centre, half = np.concatenate([centre - step, centre + step]), np.concatenate([half, half])
    bound = min(bounds)
    return ApartProof(
        shape, other, joints, verdict, bound if verdict == "apart" else -np.inf, best, best_q, spent
    )
