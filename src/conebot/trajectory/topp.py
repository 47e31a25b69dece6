"""Time-optimal laws along a fixed path when the cone's acceleration is bounded.

On a straight joint-space move q(s) = q_a + s·Δq the TCP acceleration is
``p̈ = b(s)·s̈ + c(s)·ṡ²``; the cell bounds its norm, and at a state (s, ṡ) that allows an
interval of s̈ (:func:`accel_interval`, exact). :func:`toppra_law` (no jerk bound) solves the
acceleration-level problem with TOPP-RA, the ball replaced by an inscribed polytope;
:func:`toppra_lower_bound` with a circumscribed one gives a lower bound for any law.
:func:`cone_law` (with a jerk bound, which TOPP-RA does not handle) is a jerk-limited shooting
along the interval's edges with one switch time found by bisection; its pieces have constant
jerk, so the result is an ordinary :class:`~conebot.trajectory.profile.Profile`, which the
caller checks exactly.

The formulas and each law's construction: ``docs/internals.md``, "Time-optimal laws under the
cone bound".
"""

from __future__ import annotations

import math

import numpy as np

from conebot._validate import FloatArray
from conebot.trajectory.profile import Profile, from_pieces
from conebot.trajectory.shooting import accel_interval, shoot_law

__all__ = ["accel_interval", "cone_law", "toppra_law", "toppra_lower_bound"]

TICK_S = 4e-3
"""Piece length [s] with which :func:`cone_law` follows the edges of the allowed interval."""
MARGIN = 2e-4
"""Relative margin on the bounds that :func:`cone_law` and :func:`toppra_law` follow."""
TOPPRA_GRID = 256
"""Grid intervals of s for toppra (b and c are interpolated onto it)."""
POLYTOPE_DIRECTIONS = 96
"""Directions of the polytopes that stand in for the ball |p̈| ≤ A in toppra."""


def cone_law(
    b: FloatArray,
    c: FloatArray,
    bound: float,
    v_max: float,
    a_max: float,
    j_max: float,
    *,
    tick: float = TICK_S,
    margin: float = MARGIN,
) -> Profile | None:
    """A jerk-limited law from s = 0 to 1 at rest that keeps |b·s̈ + c·ṡ²| ≤ ``bound``.

    Args:
        b: The path's b(s) on a uniform grid of s from 0 to 1, (n + 1, 3).
        c: The path's c(s) on the same grid, (n + 1, 3).
        bound: A [m/s²].
        v_max: Bound on ṡ [1/s] (may be inf).
        a_max: Bound on s̈ [1/s²].
        j_max: Bound on s⃛ [1/s³] (finite).
        tick: Piece length [s] for following the edges.
        margin: Relative margin kept from the bounds.

    Returns:
        The profile (check it exactly: between ticks the edge is followed linearly), or None
        where the shooting finds no law (the path cannot be followed from rest at this jerk).

    Example:
        >>> import numpy as np
        >>> b, c = np.tile([1.0, 0, 0], (3, 1)), np.zeros((3, 3))   # p̈ = s̈: |s̈| ≤ 2
        >>> p = cone_law(b, c, 2.0, np.inf, 10.0, 100.0)
        >>> round(p.p[-1], 12), abs(p.v[-1]) < 1e-12, max(abs(x) for x in p.a) <= 2.0
        (1.0, True, True)
    """
    res = shoot_law(
        b, c, bound * (1.0 - margin), v_max * (1.0 - margin), a_max * (1.0 - margin), j_max, tick
    )
    if res is None:
        return None  # the edge cannot be followed far enough
    pieces, s_end = res
    if not math.isfinite(s_end) or s_end <= 0.0:
        return None
    k = 1.0 / s_end  # ≈ 1 ± 1e-12: land exactly on s = 1
    return from_pieces(
        pieces[:, 0].tolist(),
        [x * k for x in pieces[:, 1].tolist()],
        [x * k for x in pieces[:, 2].tolist()],
    )


def _polytope(n: int) -> FloatArray:
    """n unit directions spread evenly over the sphere (a Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / n)
    th = math.pi * (1.0 + math.sqrt(5.0)) * i
    out: FloatArray = np.stack(
        [np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)], axis=1
    )
    return out


def _covering_cos(dirs: FloatArray) -> float:
    """cos of the largest angle from any unit vector to its nearest direction (estimated on a
    fine lattice, then made safe by one lattice spacing)."""
    probe = _polytope(20_000)
    best = np.max(probe @ dirs.T, axis=1).min()
    spacing = math.sqrt(4 * math.pi / len(probe))
    return float(math.cos(math.acos(min(float(best), 1.0)) + spacing))


def _toppra(
    b: FloatArray, c: FloatArray, bound: float, v_max: float, a_max: float, scale: float
) -> tuple[FloatArray, FloatArray] | None:
    """TOPP-RA on s ∈ [0, 1] with |s̈| ≤ a_max, ṡ ≤ v_max and the polytope n_k·p̈ ≤ scale·A.

    Returns (piece durations, s̈ on each piece) or None where toppra finds no solution."""
    import toppra  # optional at import time: only cone-bounded cells without a jerk bound
    import toppra.algorithm as algo
    import toppra.constraint as con

    toppra.setup_logging("WARNING")
    grid = np.linspace(0.0, 1.0, TOPPRA_GRID + 1)
    dirs = _polytope(POLYTOPE_DIRECTIONS)

    def accel(s: FloatArray, sd: FloatArray, sdd: FloatArray) -> FloatArray:
        x = float(np.clip(np.asarray(s).ravel()[0], 0.0, 1.0)) * (len(b) - 1)
        k = min(int(x), len(b) - 2)
        f = x - k
        bi, ci = b[k] * (1 - f) + b[k + 1] * f, c[k] * (1 - f) + c[k + 1] * f
        out: FloatArray = bi * float(np.ravel(sdd)[0]) + ci * float(np.ravel(sd)[0]) ** 2
        return out

    path = toppra.SplineInterpolator([0.0, 1.0], np.array([[0.0], [1.0]]))
    cons = [
        con.JointAccelerationConstraint(np.array([[-a_max, a_max]])),
        con.SecondOrderConstraint(
            accel,
            lambda q: dirs,
            lambda q: np.full(len(dirs), scale * bound),
            dof=1,
            discretization_scheme=con.DiscretizationType.Interpolation,
        ),
    ]
    if math.isfinite(v_max):
        cons.append(con.JointVelocityConstraint(np.array([[-v_max, v_max]])))
    inst = algo.TOPPRA(cons, path, gridpoints=grid)
    _, sd, _ = inst.compute_parameterization(0.0, 0.0)
    if sd is None or not np.all(np.isfinite(sd)):
        return None
    sd = np.maximum(np.asarray(sd, dtype=np.float64), 0.0)
    dt = 2.0 * np.diff(grid) / np.maximum(sd[:-1] + sd[1:], 1e-300)
    u = np.diff(sd) / dt  # consistent with dt: ṡ_{k+1} = ṡ_k + u_k·dt_k exactly
    return dt, u


def toppra_law(
    b: FloatArray,
    c: FloatArray,
    bound: float,
    v_max: float,
    a_max: float,
    *,
    margin: float = MARGIN,
) -> Profile | None:
    """The acceleration-level time-optimal law (no jerk bound) from toppra, with the cone ball
    replaced by an inscribed polytope and ``margin`` kept; None where toppra finds none.

    Args: as :func:`cone_law` (without the jerk bound).
    """
    dirs = _polytope(POLYTOPE_DIRECTIONS)
    res = _toppra(
        b, c, bound, v_max * (1 - margin), a_max * (1 - margin), _covering_cos(dirs) * (1 - margin)
    )
    if res is None:
        return None
    dt, u = res
    prof = from_pieces(dt.tolist(), [0.0] * len(dt), u.tolist())
    k = 1.0 / prof.p[-1]
    return from_pieces(dt.tolist(), [0.0] * len(dt), (u * k).tolist())


def toppra_lower_bound(
    b: FloatArray, c: FloatArray, bound: float, v_max: float, a_max: float
) -> float:
    """A lower bound [s] on the duration of any law under the bounds (no jerk bound, the ball
    replaced by a circumscribed polytope, so toppra's problem is a relaxation); inf if none."""
    res = _toppra(b, c, bound, v_max, a_max, 1.0)
    return math.inf if res is None else float(np.sum(res[0]))
