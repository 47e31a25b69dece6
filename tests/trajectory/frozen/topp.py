# Frozen oracle: src/conebot/trajectory/topp.py at 61f7c26, verbatim.
"""Time-optimal laws along a fixed path when the cone's acceleration is bounded.

On a straight joint-space move q(s) = q_a + s·Δq (s from 0 to 1) the TCP acceleration is

    p̈ = b(s)·s̈ + c(s)·ṡ²,   b = J(q)·Δq,   c = Δqᵀ·H(q)·Δq

(the path's first and second derivatives of the TCP position). The cell bounds its norm,
|p̈| ≤ A; the joints bound ṡ, s̈ and s⃛ (:func:`conebot.trajectory.move.path_bounds`). At a
state (s, ṡ) the bound allows the interval of s̈ where the quadratic
|b|²·s̈² + 2(b·c)ṡ²·s̈ + |c|²ṡ⁴ − A² ≤ 0 (:func:`accel_interval`, exact).

Two laws solve the minimum-time problem under these constraints:

* :func:`toppra_law` — no jerk bound: the acceleration-level problem is what TOPP-RA
  (Pham & Pham 2018, the ``toppra`` package) solves; the cone bound goes in as toppra's
  second-order constraint with the ball replaced by an inscribed polytope (so it holds), and
  toppra's piecewise-constant-s̈ answer becomes a profile. :func:`toppra_lower_bound` uses a
  circumscribed polytope instead: its duration is a lower bound for any law (reported beside
  the others).
* :func:`cone_law` — with a jerk bound, which TOPP-RA does not handle: a jerk-limited
  shooting along the path. The law starts from rest raising s̈ at the full jerk until it meets
  the upper edge of the interval and then follows that edge (the greediest jerk-limited
  acceleration); at a switch time it lowers s̈ at the full jerk to the lower edge and follows
  it; it ends with the ramp s̈ → 0 that brings ṡ to exactly 0. The switch time is found by
  bisection so that the law ends at s = 1. Every piece has constant jerk, so the result is an
  ordinary :class:`~conebot.trajectory.profile.Profile`; the edges are followed with a small
  margin (``margin``) and the caller checks the result exactly (the planner then keeps the
  faster of it and the uniform slow-down). The velocity bound is kept by capping s̈ at
  √(2·s⃛_max·(ṡ_max − ṡ)), the largest acceleration from which s̈ can still reach 0 in time.
"""

from __future__ import annotations

import math

import numpy as np

from conebot._validate import FloatArray
from conebot.trajectory.profile import Profile, from_pieces

TICK_S = 4e-3
"""Piece length [s] with which :func:`cone_law` follows the edges of the allowed interval."""
MARGIN = 2e-4
"""Relative margin on the bounds that :func:`cone_law` and :func:`toppra_law` follow."""
TOPPRA_GRID = 256
"""Grid intervals of s for toppra (b and c are interpolated onto it)."""
POLYTOPE_DIRECTIONS = 96
"""Directions of the polytopes that stand in for the ball |p̈| ≤ A in toppra."""
_BISECT = 60


def accel_interval(bb: float, bc: float, cc: float, sd: float, bound: float) -> tuple[float, float]:
    """The s̈ interval [lo, hi] the bound |b·s̈ + c·ṡ²| ≤ ``bound`` allows at speed ṡ.

    Args:
        bb: |b|².
        bc: b·c.
        cc: |c|².
        sd: ṡ.
        bound: A.

    Returns:
        (lo, hi); lo > hi (an empty interval) where ṡ is too fast for any s̈.

    Example:
        >>> accel_interval(1.0, 0.0, 0.0, 0.0, 2.0)     # |s̈| ≤ 2
        (-2.0, 2.0)
    """
    w = sd * sd
    if bb <= 1e-300:
        return (-math.inf, math.inf) if cc * w * w <= bound * bound else (1.0, -1.0)
    disc = (bc * bc - bb * cc) * w * w + bb * bound * bound
    if disc < 0.0:
        return 1.0, -1.0
    r = math.sqrt(disc)
    return (-bc * w - r) / bb, (-bc * w + r) / bb


def _products(b: FloatArray, c: FloatArray) -> tuple[list[float], list[float], list[float]]:
    return (
        np.einsum("ij,ij->i", b, b).tolist(),
        np.einsum("ij,ij->i", b, c).tolist(),
        np.einsum("ij,ij->i", c, c).tolist(),
    )


class _Shooter:
    """The jerk-limited forward integration of :func:`cone_law` for one path."""

    def __init__(
        self,
        b: FloatArray,
        c: FloatArray,
        bound: float,
        v_max: float,
        a_max: float,
        j_max: float,
        tick: float,
        margin: float,
    ) -> None:
        self.bb, self.bc, self.cc = _products(b, c)
        self.n = len(self.bb) - 1
        self.bound = bound * (1.0 - margin)
        self.v = v_max * (1.0 - margin)
        self.a = a_max * (1.0 - margin)
        self.j = j_max
        self.h = tick

    def interval(self, s: float, sd: float) -> tuple[float, float]:
        x = min(max(s, 0.0), 1.0) * self.n
        k = min(int(x), self.n - 1)
        f = x - k
        g = 1.0 - f
        lo, hi = accel_interval(
            self.bb[k] * g + self.bb[k + 1] * f,
            self.bc[k] * g + self.bc[k + 1] * f,
            self.cc[k] * g + self.cc[k + 1] * f,
            sd,
            self.bound,
        )
        if lo > hi:  # faster than any s̈ allows: brake as hard as the joints let it
            return -self.a, -self.a
        return max(lo, -self.a), min(hi, self.a)

    def accelerate(self) -> list[tuple[float, float, float, float, float]]:
        """Phase A: states (t, s, ṡ, s̈, jerk of the next tick) at every tick, until s ≥ 1
        or the edge can no longer be followed."""
        s = v = a = t = 0.0
        h, j = self.h, self.j
        out = []
        for _ in range(1_000_000):
            s1, v1 = s + v * h + a * h * h / 2, v + a * h
            hi = self.interval(s1, v1)[1]
            if math.isfinite(self.v):
                hi = min(hi, math.sqrt(2.0 * j * max(self.v - v1, 0.0)))
            jj = min(max((hi - a) / h, -j), j)
            out.append((t, s, v, a, jj))
            if s >= 1.0 or a + jj * h < -self.a:
                break
            s, v, a = (
                s + v * h + a * h * h / 2 + jj * h**3 / 6,
                v + a * h + jj * h * h / 2,
                a + jj * h,
            )
            t += h
        return out

    def brake(
        self, t0: float, s: float, v: float, a: float
    ) -> tuple[list[float], list[float], list[float], float]:
        """Phase B from a state: follow the lower edge, then the last ramp to rest.

        Returns the pieces' durations, jerks and start accelerations, and the final s."""
        h, j = self.h, self.j
        dur: list[float] = []
        jer: list[float] = []
        acc: list[float] = []
        for _ in range(1_000_000):
            s1, v1 = s + v * h + a * h * h / 2, v + a * h
            lo = self.interval(s1, v1)[0]
            jj = min(max((lo - a) / h, -j), j)
            tau = _ramp_start(v, a, jj, j, h)
            if tau is None and v + a * h + jj * h * h / 2 < 0.0:
                return dur, jer, acc, -math.inf  # it would go backwards: no law from here
            if s > 2.0:
                return dur, jer, acc, math.inf  # it cannot brake in time: far past the end
            step = h if tau is None else tau
            if step > 0.0:
                dur.append(step)
                jer.append(jj)
                acc.append(a)
                s, v, a = (
                    s + v * step + a * step * step / 2 + jj * step**3 / 6,
                    v + a * step + jj * step * step / 2,
                    a + jj * step,
                )
            if tau is not None:
                last = -a / j if a < 0.0 else 0.0
                if last > 0.0:
                    dur.append(last)
                    jer.append(j)
                    acc.append(a)
                    s += v * last + a * last * last / 2 + j * last**3 / 6
                return dur, jer, acc, s
        raise RuntimeError("the braking phase did not end")  # pragma: no cover


def _ramp_start(v: float, a: float, jj: float, j: float, h: float) -> float | None:
    """The first τ in [0, h] at which ramping s̈ up to 0 at jerk j brings ṡ to exactly 0
    (g(τ) = ṡ(τ) − s̈(τ)²/(2j) = 0 with s̈ < 0), or None if none in this tick."""

    def g(x: float) -> float:
        ax = a + jj * x
        return v + a * x + jj * x * x / 2 - (ax * ax / (2 * j) if ax < 0 else 0.0)

    if g(0.0) <= 0.0:
        return 0.0
    if g(h) > 0.0:
        return None
    lo, hi = 0.0, h
    for _ in range(_BISECT):
        mid = 0.5 * (lo + hi)
        if g(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return hi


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
    sh = _Shooter(b, c, bound, v_max, a_max, j_max, tick, margin)
    states = sh.accelerate()

    def shoot(t_sw: float) -> tuple[list[float], list[float], list[float], float]:
        k = min(int(t_sw / sh.h), len(states) - 1)
        t, s, v, a, jj = states[k]
        dur = [sh.h] * k
        jer = [st[4] for st in states[:k]]
        acc = [st[3] for st in states[:k]]
        dt = t_sw - t
        if dt > 0.0:
            dur.append(dt)
            jer.append(jj)
            acc.append(a)
            s, v, a = (
                s + v * dt + a * dt * dt / 2 + jj * dt**3 / 6,
                v + a * dt + jj * dt * dt / 2,
                a + jj * dt,
            )
        d2, j2, a2, s_end = sh.brake(t_sw, s, v, a)
        return dur + d2, jer + j2, acc + a2, s_end

    # the switch time t_sw: s_end(t_sw) − 1 is increasing; the Illinois variant of regula
    # falsi (bisection where a side is infinite) brackets its root to round-off
    lo, hi = 0.0, states[-1][0]
    f_lo, f_hi = shoot(lo)[3] - 1.0, shoot(hi)[3] - 1.0
    if f_hi < 0.0:
        return None  # the edge cannot be followed far enough
    if f_lo >= 0.0:
        hi = lo
    side = 0
    for _ in range(_BISECT):
        if hi - lo <= 1e-13 * max(hi, 1e-3):
            break
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo) if math.isfinite(f_lo + f_hi) else math.nan
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        fx = shoot(x)[3] - 1.0
        if fx < 0.0:
            lo, f_lo = x, fx
            f_hi = f_hi / 2 if side == -1 else f_hi
            side = -1
        else:
            hi, f_hi = x, fx
            f_lo = f_lo / 2 if side == 1 else f_lo
            side = 1
        if fx == 0.0:
            break
    dur, jer, acc, s_end = shoot(hi)
    if not math.isfinite(s_end) or s_end <= 0.0:
        return None
    k = 1.0 / s_end  # ≈ 1 ± 1e-12: land exactly on s = 1
    return from_pieces(dur, [x * k for x in jer], [x * k for x in acc])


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
