"""Legs: the ways from one configuration to the next — straight, via, or around a fixture.

* **Straight.** A synchronized straight move in joint space (:mod:`conebot.trajectory.move`),
  the cone level exactly, minimum-time for the law; slowed uniformly where the cell bounds the
  cone's acceleration (``k = √(a_peak / a_cone)``).
* **Via (singularities).** A straight move closer than the cell's margin to a singular set is
  replaced by two through a via configuration (the elbow bent the other way, on a grid).
* **Detour (fixtures).** A straight move that comes closer than the cell's clearance to a
  fixture is replaced by a path through one or two via configurations
  (:mod:`conebot.planning.detours`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.model.cell import Cell
from conebot.model.kinematics import level_configuration, tcp_velocity_acceleration
from conebot.model.singularity import singularity_margin
from conebot.trajectory import Law, Move, plan_move
from conebot.trajectory.move import path_bounds
from conebot.trajectory.profile import Side
from conebot.trajectory.topp import cone_law, toppra_law

MARGIN_SAMPLES = 65
"""Samples per move for the singularity-margin check (then refined around the minimum)."""
ACCEL_SAMPLES = 257
"""Samples per move for the cone-acceleration maximum (then refined around the peak)."""
ZOOM_PASSES = 2
"""Extra passes :func:`max_cone_accel` makes around the peak with ``refine=True``."""
VIA_GRID = 24
"""Elbow angles tried for a via configuration."""
PATH_GRID = 256
"""Intervals of s on which a move's b(s), c(s) are tabulated for the shaped law."""
CONE_SAFETY = 1.0 + 1e-9
"""The slow-down factor is inflated by this so round-off never leaves the bound exceeded."""

# ---------------------------------------------------------------------------------------------
# moves between configurations


def min_margins(cell: Cell, qa: FloatArray, qb: FloatArray) -> FloatArray:
    """Smallest singularity margin [m] on each straight segment qa[i] → qb[i] (each (n, 4)).

    Two vectorised passes over all segments at once: MARGIN_SAMPLES points on each, then as
    many again across the two intervals around its smallest (step ~1/2000 of the move).
    """
    arm = cell.arm
    qa, qb = np.asarray(qa, dtype=np.float64), np.asarray(qb, dtype=np.float64)
    d = (qb - qa)[:, None, :3]
    s = np.linspace(0.0, 1.0, MARGIN_SAMPLES)
    m = singularity_margin(arm, qa[:, None, :3] + s[None, :, None] * d)
    k = np.argmin(m, axis=1)
    lo, hi = s[np.maximum(k - 1, 0)], s[np.minimum(k + 1, len(s) - 1)]
    s2 = np.linspace(lo, hi, MARGIN_SAMPLES, axis=1)
    m2 = singularity_margin(arm, qa[:, None, :3] + s2[:, :, None] * d)
    out: FloatArray = np.minimum(m[np.arange(len(k)), k], np.min(m2, axis=1))
    return out


def max_cone_accel(cell: Cell, move: Move, *, refine: bool = True) -> float:
    """Largest TCP acceleration magnitude [m/s²] along a move.

    ACCEL_SAMPLES points plus both one-sided limits at the law's breakpoints (where the
    acceleration steps, the peak is often a left limit), then a second vectorised pass around
    the peak; ``refine=True`` zooms in ZOOM_PASSES more times (each ACCEL_SAMPLES points across
    the two intervals around the last peak, 128× finer each), so the peak is located to
    ~1e-9 of the move's duration; its value, quadratic in that near the peak, to round-off.
    """
    arm = cell.arm
    T = move.duration
    if T == 0.0:
        return 0.0

    def acc(tt: ArrayLike, side: Side = "right") -> FloatArray:
        q, qd, qdd, _ = move.evaluate(tt, side)
        a = tcp_velocity_acceleration(arm, q, qd, qdd)[1]
        out: FloatArray = np.sqrt(np.einsum("...i,...i->...", a, a))
        return out

    t = _accel_grid(move)
    right, left = move.evaluate(t), move.evaluate(t, "left")  # both limits at breakpoints
    q, qd, qdd = (np.concatenate([r, lf]) for r, lf in zip(right[:3], left[:3], strict=True))
    both = tcp_velocity_acceleration(arm, q, qd, qdd)[1]
    both_n = np.sqrt(np.einsum("...i,...i->...", both, both))
    a = np.maximum(both_n[: len(t)], both_n[len(t) :])
    k = int(np.argmax(a))
    best = float(a[k])
    for _ in range(1 + (ZOOM_PASSES if refine else 0)):
        lo, hi = t[max(k - 1, 0)], t[min(k + 1, len(t) - 1)]
        if not hi > lo:
            break
        t = np.linspace(lo, hi, ACCEL_SAMPLES)
        a = acc(t)
        k = int(np.argmax(a))
        best = max(best, float(a[k]))
    return best


def _accel_grid(move: Move) -> FloatArray:
    """The times :func:`max_cone_accel` samples first: a uniform grid and the breakpoints."""
    out: FloatArray = np.union1d(np.linspace(0.0, move.duration, ACCEL_SAMPLES), move.profile.t)
    return out


def cone_duration_bounds(cell: Cell, moves: Sequence[Move]) -> list[float]:
    """Lower bounds [s] on each ``cone_limited(cell, move, refine=False).duration``, for a
    fraction of its work and all moves in one batch: the peak over every 16th point of
    :func:`max_cone_accel`'s uniform grid (a subset of the points it takes the maximum over,
    so no larger than its peak) gives a slow-down no larger than the one it will find; a
    factor 1 − 1e-12 covers round-off. Used to discard candidate legs before they are timed.
    """
    limit = cell.cone_accel_max_mps2
    if limit is None or not moves:
        return [mv.duration for mv in moves]
    parts = [mv.evaluate(np.linspace(0.0, mv.duration, ACCEL_SAMPLES)[::16])[:3] for mv in moves]
    q, qd, qdd = (np.concatenate([p[i] for p in parts]) for i in range(3))
    a = tcp_velocity_acceleration(cell.arm, q, qd, qdd)[1]
    sq = np.einsum("...i,...i->...", a, a)
    ends = np.cumsum([len(p[0]) for p in parts])[:-1]
    peaks = [float(np.max(x)) for x in np.split(sq, ends)]
    return [
        mv.duration * max(1.0, math.sqrt(math.sqrt(pk) / limit)) * (1.0 - 1e-12)
        for mv, pk in zip(moves, peaks, strict=True)
    ]


def path_accel(cell: Cell, move: Move, n: int = PATH_GRID) -> tuple[FloatArray, FloatArray]:
    """The move's b(s) = J·Δq and c(s) = Δqᵀ·H·Δq on n + 1 points of s ∈ [0, 1], (n + 1, 3)
    each: its TCP acceleration is p̈ = b·s̈ + c·ṡ² (see :mod:`conebot.trajectory.topp`)."""
    d = move.delta
    q = move.q_from + np.linspace(0.0, 1.0, n + 1)[:, None] * d
    zero, dq = np.zeros_like(q), np.broadcast_to(d, q.shape)
    bc = tcp_velocity_acceleration(
        cell.arm, np.concatenate([q, q]), np.concatenate([zero, dq]), np.concatenate([dq, zero])
    )[1]
    return bc[: n + 1], bc[n + 1 :]


def shaped_law(cell: Cell, move: Move, v_cap: float = math.inf) -> Move | None:
    """The move on the same path under the time-optimal law for the cone bound and the joint
    limits (:func:`~conebot.trajectory.topp.cone_law` with a jerk bound, toppra's
    :func:`~conebot.trajectory.topp.toppra_law` without), or None where there is none.
    ``v_cap``: a further bound on the path speed ṡ [1/s] (the people sensor's,
    :mod:`conebot.planning.sensing`)."""
    limit = cell.cone_accel_max_mps2
    if limit is None or move.duration == 0.0:
        return None
    b, c = path_accel(cell, move)
    v, a, j = path_bounds(move.delta, cell.arm.limits)
    if move.law == "jerk" and math.isfinite(j):
        v = min(v, v_cap)
        prof = cone_law(b, c, limit, v, a, j)
    else:  # a bang-bang law ignores the velocity limits
        v = min(v if move.law == "trapezoid" else math.inf, v_cap)
        prof = toppra_law(b, c, limit, v, a)
    if prof is None:
        return None
    shaped = Move(move.q_from, move.q_to, prof, move.law, prof.duration / move.duration)
    if move.law != "jerk":
        # toppra's polytope sits inside the ball: play the law uniformly faster until the
        # cone bound (or a joint's acceleration or velocity limit) binds exactly
        k = max(
            math.sqrt(max_cone_accel(cell, shaped) / limit) * CONE_SAFETY,
            math.sqrt(max(abs(x) for x in prof.a) / a) * CONE_SAFETY,
            prof.peak_speed() / v * CONE_SAFETY if math.isfinite(v) else 0.0,
        )
        shaped = shaped.slowed(k)  # k < 1: faster
    return shaped


def cone_limited(cell: Cell, move: Move, *, refine: bool) -> Move:
    """The move timed so that its TCP acceleration stays within the cone bound.

    With ``refine=False`` (ranking candidate legs) the law is slowed uniformly by
    ``k = √(a_peak / a_cone)``. With ``refine=True`` (the chosen moves) the time-optimal law
    along the path (:func:`shaped_law`) is used where it is faster and its peak cone
    acceleration, found by :func:`max_cone_accel`, is within the bound; else the uniform one.
    """
    limit = cell.cone_accel_max_mps2
    if limit is None or move.duration == 0.0:
        return move
    amax = max_cone_accel(cell, move, refine=refine)
    if amax <= limit:
        return move
    uniform = move.slowed(math.sqrt(amax / limit) * CONE_SAFETY)
    if not refine:
        return uniform
    shaped = shaped_law(cell, move)
    if (
        shaped is not None
        and shaped.duration < uniform.duration
        and max_cone_accel(cell, shaped) <= limit
    ):
        return shaped
    return uniform


@dataclass(frozen=True, slots=True)
class Leg:
    """A way between two configurations: one or more rest-to-rest moves.

    Attributes:
        moves: The moves, in order, each under the joints' law (the cone bound not yet applied).
        duration: Their total duration with the cone bound (uniform slow-down) [s], for ranking.
        slowdown: Time the cone bound added to that [s].
        kind: ``"straight"``, ``"via"`` (around a singular set) or ``"detour"`` (around a
            fixture).
    """

    moves: tuple[Move, ...]
    duration: float
    slowdown: float
    kind: str

    @property
    def via(self) -> bool:
        """Whether the leg goes through a via configuration."""
        return self.kind != "straight"


def best_leg(
    cell: Cell, qa: FloatArray, qb: FloatArray, law: Law, margin: float | None = None
) -> Leg | str:
    """The fastest feasible way from qa to qb: straight, or through a via point; else a reason.
    ``margin``: the straight segment's :func:`min_margins`, where the caller has it.

    The via candidates' margins are measured in one batch, and each is timed (the cone bound's
    slow-down, the costly part) only while its moves at the joints' law could still beat the
    best so far: the slow-down only lengthens a move, so this is the same choice as timing
    every candidate (ties go to the first elbow angle, as in a plain scan).
    """
    straight = straight_leg(cell, qa, qb, law, margin)
    if isinstance(straight, Leg):
        return straight
    arm = cell.arm
    mid = 0.5 * (qa + qb)
    vias = [
        qv
        for e in np.linspace(-math.pi, math.pi, VIA_GRID, endpoint=False)
        if arm.limits.within(
            qv := level_configuration(arm, [mid[0], mid[1], e + math.pi / 2 + arm.gamma])
        )
    ]
    if not vias:
        return f"{straight}, and no via configuration avoids it"
    n = len(vias)
    m = min_margins(cell, np.array([qa] * n + vias), np.array(vias + [qb] * n)).tolist()
    cands = [
        (
            plan_move(qa, qv, arm.limits, law).duration
            + plan_move(qv, qb, arm.limits, law).duration,
            i,
        )
        for i, qv in enumerate(vias)
        if min(m[i], m[n + i]) >= cell.singularity_margin_m
    ]
    best: tuple[float, int, Leg] | None = None
    for lower, i in sorted(cands):
        if best is not None and lower > best[0]:
            break  # every later candidate takes at least this long
        first = straight_leg(cell, qa, vias[i], law, m[i])
        second = straight_leg(cell, vias[i], qb, law, m[n + i])
        if isinstance(first, Leg) and isinstance(second, Leg):
            duration = first.duration + second.duration
            if best is None or (duration, i) < best[:2]:
                best = (
                    duration,
                    i,
                    Leg(
                        first.moves + second.moves,
                        duration,
                        first.slowdown + second.slowdown,
                        "via",
                    ),
                )
    return best[2] if best is not None else f"{straight}, and no via configuration avoids it"


def straight_leg(
    cell: Cell, qa: FloatArray, qb: FloatArray, law: Law, margin: float | None = None
) -> Leg | str:
    """The straight move from ``qa`` to ``qb`` (slowed for the cone bound), or why not.

    Returns a reason instead when the move passes closer to a singular set than the cell's
    singularity margin (``margin``: its :func:`min_margins`, computed here where not given);
    the cone-bound slow-down here ranks legs and is made exact later.
    """
    m = float(min_margins(cell, qa[None], qb[None])[0]) if margin is None else margin
    if m < cell.singularity_margin_m:
        return (
            f"the straight move passes {m:.4g} m from a singular set (margin required "
            f"{cell.singularity_margin_m:g} m)"
        )
    move = plan_move(qa, qb, cell.arm.limits, law)
    slowed = cone_limited(cell, move, refine=False)  # its duration ranks the leg
    # the leg keeps the move at the joints' law: _assemble times the chosen ones exactly
    return Leg((move,), slowed.duration, slowed.duration - move.duration, "straight")
