"""A 1-D motion made of constant-jerk pieces, evaluated analytically.

Profiles hold plain tuples of floats: building one costs a couple of microseconds (it is
done for every candidate move while planning); :func:`evaluate` converts them to arrays.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray


class Profile(NamedTuple):
    """Piecewise-constant-jerk motion, starting at time 0.

    Attributes:
        t: Breakpoint times (K + 1 values) [s], t[0] = 0, non-decreasing; t[-1] is the duration.
        p: Position at each breakpoint (K + 1).
        v: Velocity at each breakpoint (K + 1).
        a: Acceleration at the start of each piece (right limit), then the final one (K + 1).
        j: Jerk on each piece (K) (0 for bang-bang and trapezoid laws).
    """

    t: tuple[float, ...]
    p: tuple[float, ...]
    v: tuple[float, ...]
    a: tuple[float, ...]
    j: tuple[float, ...]

    @property
    def duration(self) -> float:
        """Duration [s]."""
        return self.t[-1]

    def turning_times(self) -> tuple[float, ...]:
        """Instants inside pieces where the acceleration crosses 0 (the velocity turns) [s].

        With the breakpoints they hold every extremum of the velocity: on a piece the
        acceleration is linear, so the velocity peaks at a piece end or where s̈ = 0.
        """
        out = []
        for k, jj in enumerate(self.j):
            a0 = self.a[k]
            dt = self.t[k + 1] - self.t[k]
            if jj != 0.0 and dt > 0.0:
                tau = -a0 / jj
                if 0.0 < tau < dt:
                    out.append(self.t[k] + tau)
        return tuple(out)

    def peak_speed(self) -> float:
        """The largest |velocity| over the whole profile (exact, pieces' interiors included)."""
        best = max(abs(v) for v in self.v)
        for k, jj in enumerate(self.j):
            a0 = self.a[k]
            tau = -a0 / jj if jj != 0.0 else -1.0
            if 0.0 < tau < self.t[k + 1] - self.t[k]:
                best = max(best, abs(self.v[k] + a0 * tau + jj * tau * tau / 2))
        return best

    def position_at(self, t: float) -> float:
        """Position at one time t [s], as :func:`evaluate` gives it (the same operations; the
        cubic term can differ in its last bit, numpy's vectorised τ**3 rounding differently
        from libm's pow), without building arrays: for callers that step one tick at a time.
        """
        T = self.t
        tc = min(max(t, 0.0), T[-1])
        k = min(max(bisect.bisect_right(T, tc) - 1, 0), len(self.j) - 1)
        tau = tc - T[k]
        return self.p[k] + self.v[k] * tau + self.a[k] * tau * tau / 2 + self.j[k] * tau**3 / 6

    def scaled(self, k: float) -> Profile:
        """The same motion played k times slower (v/k, a/k², j/k³)."""
        k2, k3 = k * k, k * k * k
        return Profile(
            tuple(x * k for x in self.t),
            self.p,
            tuple(x / k for x in self.v),
            tuple(x / k2 for x in self.a),
            tuple(x / k3 for x in self.j),
        )


def from_pieces(
    durations: Sequence[float], jerks: Sequence[float], a0: Sequence[float], p0: float = 0.0
) -> Profile:
    """Build a profile from rest from piece durations, jerks and start accelerations.

    Each piece k lasts ``durations[k]`` with jerk ``jerks[k]`` and starts with acceleration
    ``a0[k]`` (allowing the instantaneous acceleration switches of bang-bang laws). Velocity
    and position are integrated exactly, piece by piece.
    """
    t, p, v, a = [0.0], [p0], [0.0], []
    for dt, jj, ai in zip(durations, jerks, a0, strict=True):
        pi, vi = p[-1], v[-1]
        t.append(t[-1] + dt)
        p.append(pi + vi * dt + ai * dt * dt / 2 + jj * dt * dt * dt / 6)
        v.append(vi + ai * dt + jj * dt * dt / 2)
        a.append(ai)
    last = a0[-1] + jerks[-1] * durations[-1] if len(a0) else 0.0
    a.append(last)
    return Profile(tuple(t), tuple(p), tuple(v), tuple(a), tuple(float(x) for x in jerks))


Side = Literal["right", "left"]


def evaluate(profile: Profile, t: ArrayLike, side: Side = "right") -> tuple[FloatArray, ...]:
    """Position, velocity, acceleration and jerk at times t (any shape) [s].

    Times before 0 give the start state, times after the duration the (resting) end state.
    At a breakpoint the right-hand limit is returned, or with ``side="left"`` the left-hand
    one (the end of the piece before it): where the acceleration steps, both are needed.
    """
    ta = np.asarray(t, dtype=np.float64)
    T = np.asarray(profile.t)
    P, V, A, J = (np.asarray(x) for x in (profile.p, profile.v, profile.a, profile.j))
    tc = np.clip(ta, 0.0, T[-1])
    k = np.clip(np.searchsorted(T, tc, side=side) - 1, 0, len(J) - 1)
    tau = tc - T[k]
    jj = J[k]
    a0, v0, p0 = A[k], V[k], P[k]
    pos = p0 + v0 * tau + a0 * tau * tau / 2 + jj * tau**3 / 6
    vel = v0 + a0 * tau + jj * tau * tau / 2
    acc = a0 + jj * tau
    rest = (ta > T[-1]) | (ta < 0) if side == "left" else (ta >= T[-1]) | (ta < 0)
    return pos, np.where(rest, 0.0, vel), np.where(rest, 0.0, acc), np.where(rest, 0.0, jj)
