"""How fast the arm moves on each plan segment: bounds on the speed of its points and on how
fast each pair's signed distance can change.

From the plan itself: on each move every joint's peak speed is |Δq_j| times the law's peak ṡ
(:func:`joint_speed_bounds`); a point of a shape moves no faster than Σ_j |q̇_j|·ℓ_j, ℓ_j its
largest distance from joint j's axis (:func:`robot_speed_bound` for the whole arm,
:func:`shape_speed_bounds` per shape, :func:`pair_speed_bounds` per pair);
:func:`interval_bound` turns the per-segment bounds into one over any time interval. The
contact check (:mod:`conebot.collision.contacts`) proves its samples' neighbourhoods with them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.pairs import SHAPES, Pair
from conebot.model.cell import Cell
from conebot.trajectory.plan import Plan


def joint_speed_bounds(plan: Plan) -> FloatArray:
    """Each joint's peak speed on each plan segment, (segments, 4) [rad/s]: |Δq_j| times the
    law's peak ṡ (0 on a dwell)."""
    out = np.zeros((len(plan.segments), 4))
    for k, seg in enumerate(plan.segments):
        if seg.move is not None:
            out[k] = np.abs(seg.move.delta) * seg.move.profile.peak_speed()
    return out


def point_speed_levers(cell: Cell) -> FloatArray:
    """How far any point of the arm (links and cone) can be from each joint's axis [m] (4,):
    a point moves no faster than Σ_j |q̇_j|·lever_j (:func:`robot_speed_bound`)."""
    arm = cell.arm
    r = max(cell.geometry.link_radius + (cell.geometry.cone_radius,))
    reach = arm.a2 + arm.a3 + arm.a4 + r  # from joint 2 (and radially from the base axis)
    return np.array([reach, reach, arm.a3 + arm.a4 + r, arm.a4 + r])


def robot_speed_bound(
    cell: Cell, plan: Plan, joint_speeds: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Segment start times and a bound on the speed of any point of the arm on each [m/s]
    (from :func:`joint_speed_bounds`, which can be given, and :func:`point_speed_levers`)."""
    lever = point_speed_levers(cell)
    qdot = joint_speed_bounds(plan) if joint_speeds is None else joint_speeds
    starts = [seg.start_s for seg in plan.segments]
    bounds = [
        float(qdot[k] @ lever) if seg.move is not None else 0.0
        for k, seg in enumerate(plan.segments)
    ]
    return np.array(starts), np.array(bounds)


def shape_speed_bounds(
    cell: Cell, plan: Plan, joint_speeds: FloatArray | None = None
) -> FloatArray:
    """A bound on the speed of any point of each shape on each plan segment [m/s].

    Per shape, tighter than :func:`robot_speed_bound` (the whole
    arm): link i (frame origins i − 1 to i) moves with joints 1..i only; joint j turns it about an
    axis through origin j − 1 (joint 1: the base axis), at most a_j + … + a_i plus its radius
    away (the triangle inequality along the chain; the cone at the TCP is link 4's end with
    the cone's radius). Link 1 is the base column on the joint-1 axis, a capsule that turning
    about its own axis leaves unchanged: its speed is 0.

    Args:
        cell: The cell.
        plan: The plan.
        joint_speeds: :func:`joint_speed_bounds` of the plan, if at hand.

    Returns:
        (segments, len(SHAPES)) [m/s]; 0 on a dwell.
    """
    arm, g = cell.arm, cell.geometry
    a = (0.0, arm.a2, arm.a3, arm.a4)  # link i's length, origin i − 1 → i (i = 2..4)
    radius = (*g.link_radius, g.cone_radius)
    lever = np.zeros((len(SHAPES), 4))
    for i in range(1, len(SHAPES)):  # link2, link3, link4, cone (= link 4's end)
        last = min(i, 3)  # the last link of the chain that carries the shape
        lever[i, 0] = sum(a[1 : last + 1]) + radius[i]
        for j in range(1, last + 1):
            lever[i, j] = sum(a[j : last + 1]) + radius[i]
    qdot = joint_speed_bounds(plan) if joint_speeds is None else joint_speeds
    out: FloatArray = qdot @ lever.T
    return out


def pair_speed_bounds(
    cell: Cell, plan: Plan, pairs: Sequence[Pair], joint_speeds: FloatArray
) -> FloatArray:
    """A bound on how fast each pair's distance changes on each plan segment, the obstacle's
    own speed left out, (segments, P) [m/s]: its shape's :func:`shape_speed_bounds` (plus
    the other link's for a self pair). Turning joint 1 maps the base column and a level floor
    onto themselves, so pairs with them do not change with q1: their bound leaves joint 1 out.

    Args:
        cell: The cell.
        plan: The plan.
        pairs: The pairs.
        joint_speeds: :func:`joint_speed_bounds` of the plan (segments, 4) [rad/s].
    """
    shape = shape_speed_bounds(cell, plan, joint_speeds)
    turned = shape_speed_bounds(cell, plan, joint_speeds * np.array([0.0, 1.0, 1.0, 1.0]))
    fl = cell.geometry.floor
    level = fl is not None and fl.normal[0] == 0.0 and fl.normal[1] == 0.0
    axial = np.array(
        [
            (p.kind == "self" and p.obstacle == "link1") or (p.kind == "floor" and level)
            for p in pairs
        ],
        dtype=bool,
    )
    of = [SHAPES.index(p.shape) for p in pairs]
    other = [p.index if p.kind == "self" else 0 for p in pairs]
    self_pair = np.array([p.kind == "self" for p in pairs], dtype=bool)
    out: FloatArray = np.where(axial, turned[:, of], shape[:, of]) + np.where(
        self_pair, shape[:, other], 0.0
    )
    return out


def interval_bound(seg_t: FloatArray, seg_v: FloatArray) -> Callable[..., FloatArray]:
    """The contact check's bound on |ḋ| over time intervals, from one per plan segment.

    Args:
        seg_t: Segment start times (segments,) [s].
        seg_v: The bound on each segment for each pair (segments, P) [m/s].

    Returns:
        ``lipschitz(t0 (m,), t1 (m,), cols (m,) or None)``: the bound for pair cols[k] over
        [t0[k], t1[k]] (m,), or for every pair (m, P): the max over the segments the interval
        overlaps (never smaller on a longer interval) [m/s].
    """
    cm = np.maximum.accumulate(seg_v, axis=0)

    def lipschitz(t0: FloatArray, t1: FloatArray, cols: np.ndarray | None) -> FloatArray:
        # the segments holding t0 and t1 (searchsorted − 1 lies in [−1, len − 1])
        i0 = np.maximum(np.searchsorted(seg_t, t0, side="right") - 1, 0)
        i1 = np.maximum(np.searchsorted(seg_t, t1, side="left") - 1, 0)
        at = (i0, i1) if cols is None else ((i0, cols), (i1, cols))
        rob = np.maximum(seg_v[at[0]], seg_v[at[1]])
        if len(seg_t) > 1:  # an interval spanning more than two segments: take the max between
            span = i1 > i0 + 1  # (a cheap upper bound when i1 > i0 + 1)
            if np.any(span):
                rob = np.where(span[:, None] if cols is None else span, cm[at[1]], rob)
        out: FloatArray = rob
        return out

    return lipschitz
