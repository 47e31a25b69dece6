"""The jerk-limited shooting along a path under the cone bound, as compiled kernels.

:func:`conebot.trajectory.topp.cone_law` describes the law (greediest jerk-limited
acceleration along the upper edge of the allowed s̈ interval, a switch time, the lower edge,
the last ramp to rest) and calls :func:`shoot_law` here. The shooting is scalar loops over
ticks — thousands per path, and a bisection over the switch time that repeats the braking
phase some 40 times — so it is compiled (:mod:`conebot.model._jit`): it runs only for cells
with a cone-acceleration bound and a jerk-limited law, where planning one order already takes
tenths of a second, so loading the kernels (≈ 0.7 s once per process) is paid by few orders.

The arithmetic is the one of the Python shooter it replaced (issue 25), operation for
operation, so under ``NUMBA_DISABLE_JIT=1`` it gives the same bits (tested against the frozen
copy in tests/trajectory/frozen); compiled, LLVM may fuse a multiply and an add, and the
bisected switch time then moves in its last bits, the law's duration by ~1e-12 relative.
"""

from __future__ import annotations

import math

import numpy as np

from conebot._validate import FloatArray
from conebot.model._jit import c_array, kernel

BISECT = 60
"""Iterations of the switch time's bracketing (and of the last ramp's start in a tick)."""
MAX_TICKS = 1_000_000
"""Ticks after which a phase gives up (the law would last over an hour at 4 ms a tick)."""
NONE = -2
"""What ``_law`` returns as its piece count where no law exists."""


@kernel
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
        if cc * w * w <= bound * bound:
            return -math.inf, math.inf
        return 1.0, -1.0
    disc = (bc * bc - bb * cc) * w * w + bb * bound * bound
    if disc < 0.0:
        return 1.0, -1.0
    r = math.sqrt(disc)
    return (-bc * w - r) / bb, (-bc * w + r) / bb


@kernel
def _edges(
    bb: FloatArray, bc: FloatArray, cc: FloatArray, s: float, sd: float, bound: float, a_max: float
) -> tuple[float, float]:
    """The interval at (s, ṡ), b and c interpolated linearly on the grid, clipped to ±a_max
    (or pinned to −a_max, braking as hard as the joints allow, where it is empty)."""
    n = bb.shape[0] - 1
    x = min(max(s, 0.0), 1.0) * n
    k = min(int(x), n - 1)
    f = x - k
    g = 1.0 - f
    lo, hi = accel_interval(
        bb[k] * g + bb[k + 1] * f, bc[k] * g + bc[k + 1] * f, cc[k] * g + cc[k + 1] * f, sd, bound
    )
    if lo > hi:
        return -a_max, -a_max
    return max(lo, -a_max), min(hi, a_max)


@kernel
def _advance(s: float, v: float, a: float, jj: float, dt: float) -> tuple[float, float, float]:
    """(s, ṡ, s̈) after dt at constant jerk jj (the one cubic step of every phase)."""
    return (
        s + v * dt + a * dt * dt / 2 + jj * dt**3.0 / 6,
        v + a * dt + jj * dt * dt / 2,
        a + jj * dt,
    )


@kernel
def _accelerate(
    bb: FloatArray,
    bc: FloatArray,
    cc: FloatArray,
    bound: float,
    v_max: float,
    a_max: float,
    j: float,
    h: float,
    states: FloatArray,
) -> int:
    """Phase A into ``states`` (rows t, s, ṡ, s̈, jerk of the next tick), until s ≥ 1 or the
    edge can no longer be followed; the row count, or −1 where ``states`` is too short."""
    s = v = a = t = 0.0
    n = 0
    for _ in range(MAX_TICKS):
        s1, v1 = s + v * h + a * h * h / 2, v + a * h
        hi = _edges(bb, bc, cc, s1, v1, bound, a_max)[1]
        if math.isfinite(v_max):
            hi = min(hi, math.sqrt(2.0 * j * max(v_max - v1, 0.0)))
        jj = min(max((hi - a) / h, -j), j)
        if n == states.shape[0]:
            return -1
        states[n, 0], states[n, 1], states[n, 2], states[n, 3], states[n, 4] = t, s, v, a, jj
        n += 1
        if s >= 1.0 or a + jj * h < -a_max:
            break
        s, v, a = _advance(s, v, a, jj, h)
        t += h
    return n


@kernel
def _ramp_start(v: float, a: float, jj: float, j: float, h: float) -> float:
    """The first τ in [0, h] at which ramping s̈ up to 0 at jerk j brings ṡ to exactly 0
    (g(τ) = ṡ(τ) − s̈(τ)²/(2j) = 0 with s̈ < 0), or −1 if none in this tick."""
    ax = a
    if v - (ax * ax / (2 * j) if ax < 0 else 0.0) <= 0.0:
        return 0.0
    ax = a + jj * h
    if v + a * h + jj * h * h / 2 - (ax * ax / (2 * j) if ax < 0 else 0.0) > 0.0:
        return -1.0
    lo, hi = 0.0, h
    for _ in range(BISECT):
        mid = 0.5 * (lo + hi)
        ax = a + jj * mid
        if v + a * mid + jj * mid * mid / 2 - (ax * ax / (2 * j) if ax < 0 else 0.0) > 0.0:
            lo = mid
        else:
            hi = mid
    return hi


@kernel
def _put(pieces: FloatArray, n: int, duration: float, jerk: float, acc: float) -> int:
    """Row n of ``pieces`` ← (duration, jerk, start s̈); the next row, or −1 where ``pieces`` is
    full (with no rows at all it records nothing: the piece is only counted)."""
    if pieces.shape[0] == 0:
        return n + 1
    if n == pieces.shape[0]:
        return -1
    pieces[n, 0], pieces[n, 1], pieces[n, 2] = duration, jerk, acc
    return n + 1


@kernel
def _brake(
    bb: FloatArray,
    bc: FloatArray,
    cc: FloatArray,
    bound: float,
    a_max: float,
    j: float,
    h: float,
    s: float,
    v: float,
    a: float,
    pieces: FloatArray,
    n: int,
) -> tuple[int, float]:
    """Phase B from a state: follow the lower edge, then the last ramp to rest; its pieces
    (duration, jerk, start s̈) go into rows n… of ``pieces`` (none where it has no rows).

    Returns the row count after them (−1 where ``pieces`` is too short) and the final s
    (−inf: it would go backwards; inf: it cannot brake in time)."""
    for _ in range(MAX_TICKS):
        s1, v1 = s + v * h + a * h * h / 2, v + a * h
        lo = _edges(bb, bc, cc, s1, v1, bound, a_max)[0]
        jj = min(max((lo - a) / h, -j), j)
        tau = _ramp_start(v, a, jj, j, h)
        if tau < 0.0 and v + a * h + jj * h * h / 2 < 0.0:
            return n, -math.inf
        if s > 2.0:
            return n, math.inf
        step = h if tau < 0.0 else tau
        if step > 0.0:
            n = _put(pieces, n, step, jj, a)
            if n < 0:
                return -1, s
            s, v, a = _advance(s, v, a, jj, step)
        if tau >= 0.0:
            last = -a / j if a < 0.0 else 0.0
            if last > 0.0:
                n = _put(pieces, n, last, j, a)
                if n < 0:
                    return -1, s
                s += v * last + a * last * last / 2 + j * last**3.0 / 6
            return n, s
    return n, math.nan  # pragma: no cover - the braking phase did not end


@kernel
def _shoot(
    bb: FloatArray,
    bc: FloatArray,
    cc: FloatArray,
    bound: float,
    a_max: float,
    j: float,
    h: float,
    states: FloatArray,
    count: int,
    t_sw: float,
    pieces: FloatArray,
) -> tuple[int, float]:
    """The law that leaves phase A at ``t_sw``: its pieces into ``pieces`` (none where it has
    no rows), their count (−1: too short), and the final s."""
    k = min(int(t_sw / h), count - 1)
    t, s, v, a, jj = states[k, 0], states[k, 1], states[k, 2], states[k, 3], states[k, 4]
    n = k
    if pieces.shape[0] > 0:
        if k > pieces.shape[0]:
            return -1, s
        for i in range(k):
            pieces[i, 0], pieces[i, 1], pieces[i, 2] = h, states[i, 4], states[i, 3]
    dt = t_sw - t
    if dt > 0.0:
        n = _put(pieces, n, dt, jj, a)
        if n < 0:
            return -1, s
        s, v, a = _advance(s, v, a, jj, dt)
    return _brake(bb, bc, cc, bound, a_max, j, h, s, v, a, pieces, n)


@kernel
def _law(
    bb: FloatArray,
    bc: FloatArray,
    cc: FloatArray,
    bound: float,
    v_max: float,
    a_max: float,
    j: float,
    h: float,
    states: FloatArray,
    pieces: FloatArray,
) -> tuple[int, float]:
    """Phase A, the switch time (Illinois regula falsi, bisection where a side is infinite)
    and the final law's pieces. Returns (piece count, final s); the count is −1 where an
    array is too short and NONE where the edge cannot be followed far enough."""
    count = _accelerate(bb, bc, cc, bound, v_max, a_max, j, h, states)
    if count < 0:
        return -1, 0.0
    none = np.empty((0, 3))
    lo, hi = 0.0, states[count - 1, 0]
    f_lo = _shoot(bb, bc, cc, bound, a_max, j, h, states, count, lo, none)[1] - 1.0
    f_hi = _shoot(bb, bc, cc, bound, a_max, j, h, states, count, hi, none)[1] - 1.0
    if f_hi < 0.0:
        return NONE, 0.0
    if f_lo >= 0.0:
        hi = lo
    side = 0
    for _ in range(BISECT):
        if hi - lo <= 1e-13 * max(hi, 1e-3):
            break
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo) if math.isfinite(f_lo + f_hi) else math.nan
        if not lo < x < hi:
            x = 0.5 * (lo + hi)
        fx = _shoot(bb, bc, cc, bound, a_max, j, h, states, count, x, none)[1] - 1.0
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
    return _shoot(bb, bc, cc, bound, a_max, j, h, states, count, hi, pieces)


def shoot_law(
    b: FloatArray,
    c: FloatArray,
    bound: float,
    v_max: float,
    a_max: float,
    j_max: float,
    tick: float,
) -> tuple[FloatArray, float] | None:
    """The shooting of :func:`~conebot.trajectory.topp.cone_law` with its bounds as given
    (margins already applied): the pieces (rows duration, jerk, start s̈) and the final s,
    or None where the edge cannot be followed far enough."""
    bb = c_array(np.einsum("ij,ij->i", b, b))
    bc = c_array(np.einsum("ij,ij->i", b, c))
    cc = c_array(np.einsum("ij,ij->i", c, c))
    cap = 8192
    while True:
        states, pieces = np.empty((cap, 5)), np.empty((2 * cap + 64, 3))
        n, s_end = _law(bb, bc, cc, bound, v_max, a_max, j_max, tick, states, pieces)
        if n == NONE:
            return None
        if n >= 0:
            return pieces[:n], s_end
        if cap >= MAX_TICKS:  # pragma: no cover - a law of over an hour
            raise RuntimeError("the shooting along the path did not end")
        cap *= 4
