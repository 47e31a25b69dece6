"""A synchronized straight move in joint space: q(t) = q_from + Δq·s(t).

All joints share one time law s(t) from 0 to 1, so q stays on the straight segment and any
linear relation between the joints holds exactly along the move — in particular the level
cone q4 = γ − q2 − q3. Joint j's limits bound the law through |Δq_j|:
``ṡ ≤ v_j/|Δq_j|``, ``s̈ ≤ a_j/|Δq_j|``, ``s⃛ ≤ jerk_j/|Δq_j|``, so the shared law is the
time-optimal one for the most constrained joint, joint 4 included. For bang-bang this gives
``T = max_j 2·√(|Δq_j| / a_j)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.model.arm import JointLimits
from conebot.trajectory.laws import Law, make_profile
from conebot.trajectory.profile import Profile, Side, evaluate

MIN_MOTION_RAD = 1e-12
"""Moves whose largest joint displacement is at most this [rad] take no time (round-off)."""


@dataclass(frozen=True, slots=True)
class Move:
    """A rest-to-rest straight joint-space move.

    Attributes:
        q_from: Start configuration (4,) [rad].
        q_to: End configuration (4,) [rad].
        profile: The shared time law s(t), 0 → 1 (dimensionless, time in [s]).
        law: Name of the law used.
        time_scale: Factor ≥ 1 by which the law was slowed down after planning (1 = none).
    """

    q_from: FloatArray
    q_to: FloatArray
    profile: Profile
    law: Law
    time_scale: float = 1.0

    @property
    def duration(self) -> float:
        """Duration [s]."""
        return self.profile.duration

    @property
    def delta(self) -> FloatArray:
        """q_to − q_from (4,) [rad]."""
        return self.q_to - self.q_from

    def evaluate(
        self, t: ArrayLike, side: Side = "right"
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """q, q̇, q̈, q⃛ at times t (any shape, seconds from the move's start), each (..., 4).

        ``side="left"`` gives left-hand limits at the law's breakpoints (see
        :func:`~conebot.trajectory.profile.evaluate`).
        """
        s, sd, sdd, sddd = evaluate(self.profile, t, side)
        d = self.delta
        return (
            self.q_from + s[..., None] * d,
            sd[..., None] * d,
            sdd[..., None] * d,
            sddd[..., None] * d,
        )

    def slowed(self, factor: float) -> Move:
        """The same path, uniformly slowed by k = ``factor``: velocities /k, accelerations /k²."""
        k = float(factor)
        return Move(self.q_from, self.q_to, self.profile.scaled(k), self.law, self.time_scale * k)


def path_bounds(delta: FloatArray, limits: JointLimits) -> tuple[float, float, float]:
    """Bounds (ṡ, s̈, s⃛) on the shared law implied by every joint's limits."""
    v = a = j = math.inf
    for dq, vj, aj, jj in zip(
        np.abs(delta).tolist(), limits.velocity, limits.acceleration, limits.jerk, strict=True
    ):
        if dq > 0.0:
            v = min(v, vj / dq)
            a = min(a, aj / dq)
            j = min(j, jj / dq)
    return v, a, j


def plan_move(q_from: ArrayLike, q_to: ArrayLike, limits: JointLimits, law: Law) -> Move:
    """The minimum-time synchronized straight move under ``law`` and the joint limits.

    Args:
        q_from: Start configuration (4,) [rad].
        q_to: End configuration (4,) [rad].
        limits: Joint limits (velocity, acceleration, jerk used per the law).
        law: ``"bang-bang"`` (acceleration only), ``"trapezoid"`` (+ velocity) or
            ``"jerk"`` (+ jerk, closed form).

    Example:
        >>> from conebot import seed_arm
        >>> m = plan_move([0, 0, 0, 0], [math.pi / 2, 0, 0, 0], seed_arm().limits, "bang-bang")
        >>> round(m.duration, 4)      # 2·√((π/2) / (10 °/s²))
        6.0
    """
    a = check_array(q_from, 4, "q_from")
    b = check_array(q_to, 4, "q_to")
    v_s, a_s, j_s = path_bounds(b - a, limits)
    if float(np.max(np.abs(b - a))) <= MIN_MOTION_RAD:  # no motion (round-off at most)
        return Move(a.copy(), b.copy(), make_profile("bang-bang", 0.0, 1.0, 1.0, 1.0), law)
    return Move(a.copy(), b.copy(), make_profile(law, 1.0, v_s, a_s, j_s), law)
