"""Minimum-time rest-to-rest laws for a distance D ≥ 0 under symmetric bounds.

* :func:`bang_bang` — acceleration bound only (the paper's law): accelerate at +a for
  t_s = √(D/a), then decelerate at −a; T = 2√(D/a). (The paper's text has the deceleration
  law as "2αt_s t²"; the right law is θ(t) = −αt²/2 + 2αt_s·t − αt_s².)
* :func:`trapezoid` — velocity and acceleration bounds: the bang-bang law capped at v.
* :func:`jerk_limited` — velocity, acceleration and jerk bounds, time-optimal, in closed form
  (seven phases; ruckig, the reference, is its oracle in the tests).
"""

from __future__ import annotations

import math
from typing import Literal

from conebot.errors import InputError
from conebot.trajectory.profile import Profile, from_pieces

_new = tuple.__new__  # builds the Profile NamedTuple without its Python-level __new__

Law = Literal["bang-bang", "trapezoid", "jerk"]
LAWS: tuple[Law, ...] = ("bang-bang", "trapezoid", "jerk")
"""The time laws by name: acceleration only, + velocity, + jerk (ruckig)."""


def _check(distance: float, **bounds: float) -> None:
    if not (math.isfinite(distance) and distance >= 0):
        raise InputError(f"distance must be finite and ≥ 0, got {distance}")
    for name, value in bounds.items():
        if math.isnan(value) or value <= 0:
            raise InputError(f"{name} must be > 0 (inf allowed), got {value}")


def bang_bang(distance: float, a_max: float) -> Profile:
    """Minimum-time rest-to-rest profile under |a| ≤ a_max.

    Example:
        >>> p = bang_bang(math.pi / 2, math.radians(20))   # the paper's worked example
        >>> round(p.t[1], 4), round(p.duration, 4)
        (2.1213, 4.2426)
    """
    if not (0.0 <= distance < math.inf and 0.0 < a_max < math.inf):
        _check(distance, a_max=a_max)
        raise InputError(f"a_max must be finite for a bang-bang law, got {a_max}")
    ts = math.sqrt(distance / a_max)  # written out: this runs for every candidate move
    return Profile(
        (0.0, ts, ts + ts),
        (0.0, 0.5 * distance, distance),
        (0.0, a_max * ts, 0.0),
        (a_max, -a_max, -a_max),
        (0.0, 0.0),
    )


def trapezoid(distance: float, v_max: float, a_max: float) -> Profile:
    """Minimum-time rest-to-rest profile under |v| ≤ v_max and |a| ≤ a_max."""
    if not (0.0 <= distance < math.inf and 0.0 < v_max and 0.0 < a_max < math.inf):
        _check(distance, v_max=v_max, a_max=a_max)
        raise InputError(f"a_max must be finite for a trapezoid law, got {a_max}")
    ta = v_max / a_max
    d_acc = 0.5 * a_max * ta * ta
    if d_acc + d_acc >= distance:  # never reaches v_max: bang-bang
        return bang_bang(distance, a_max)
    cruise = (distance - d_acc - d_acc) / v_max
    return Profile(
        (0.0, ta, ta + cruise, ta + cruise + ta),
        (0.0, d_acc, distance - d_acc, distance),
        (0.0, v_max, v_max, 0.0),
        (a_max, 0.0, -a_max, -a_max),
        (0.0, 0.0, 0.0),
    )


def jerk_limited(distance: float, v_max: float, a_max: float, j_max: float) -> Profile:
    """Time-optimal rest-to-rest profile under velocity, acceleration and jerk bounds.

    Closed form, seven phases ``[t_j, t_a, t_j, t_v, t_j, t_a, t_j]`` with jerks
    ``(+J, 0, −J, 0, −J, 0, +J)`` (phases of zero length where a bound is not reached): the
    motion rises to a peak velocity V_p and falls back symmetrically. Reaching V_p from rest
    takes ``t_j = A/J``, ``t_a = V_p/A − A/J`` when ``V_p·J ≥ A²`` (the acceleration bound is
    reached), else ``t_j = √(V_p/J)``, ``t_a = 0``, and covers ``V_p·(2t_j + t_a)/2``. V_p is
    v_max when twice that fits in the distance (then it cruises for t_v); otherwise the two
    ramps meet: ``t_j = ∛(D/2J)`` if ``D < 2A³/J²``, else ``t_j = A/J`` and t_a the positive
    root of ``A·(t_a + t_j)(t_a + 2t_j) = D``. ruckig (the time-optimal reference) is the
    oracle in the tests, on tens of thousands of random problems.

    ``v_max`` and ``j_max`` may be inf, and so may ``a_max`` when j_max is finite; with
    ``j_max = inf`` this is the bang-bang (or trapezoid) law, its acceleration steps held by
    zero-length jerk phases.

    Raises:
        InputError: If distance < 0 or not finite, a bound is ≤ 0 or NaN, or both a_max and
            j_max are inf (the velocity would step).

    Example:
        >>> p = jerk_limited(1.0, 0.5, 0.3, 1.0)
        >>> round(p.duration, 12), p.j
        (3.966666666667, (1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0))
    """
    inf = math.inf
    if not (
        0.0 <= distance < inf
        and v_max > 0
        and a_max > 0
        and j_max > 0
        and (a_max < inf or j_max < inf)
    ):
        _check(distance, v_max=v_max, a_max=a_max, j_max=j_max)
        raise InputError(
            f"a_max and j_max cannot both be inf (got {a_max}, {j_max}): the velocity would step"
        )
    if distance == 0.0:
        return from_pieces((0.0,), (0.0,), (0.0,))
    D, A, J = distance + 0.0, a_max + 0.0, j_max + 0.0  # ints to floats, cheaply
    tv = 0.0
    if v_max < inf:  # try cruising at v_max
        if v_max * J >= A * A:
            tj = A / J  # 0 for J = inf
            ta = max(v_max / A - tj, 0.0)
        else:
            tj = math.sqrt(v_max / J)
            ta = 0.0
        cruise = D - v_max * (tj + tj + ta)
        if cruise > 0.0:
            tv = cruise / v_max
    if tv == 0.0:  # no cruise: the two ramps meet at the peak velocity
        if J < inf and (A == inf or D * J * J < 2.0 * A * A * A):
            tj = (0.5 * D / J) ** (1.0 / 3.0)
            ta = 0.0
        else:
            tj = A / J
            r = D / A
            ta = max(2.0 * (r - 2.0 * tj * tj) / (3.0 * tj + math.sqrt(tj * tj + 4.0 * r)), 0.0)
    if J < inf:
        jj = J
        ap = J * tj if J * tj < A else A  # the peak acceleration (J·t_j = A once reached)
    else:
        ap, jj = A, 0.0  # an infinite jerk lives in zero-length phases
    v1 = 0.5 * jj * tj * tj
    p1 = v1 * tj / 3.0
    v2 = v1 + ap * ta
    p2 = p1 + (v1 + 0.5 * ap * ta) * ta
    v3 = v2 + ap * tj - v1
    if tv > 0.0:  # cruising at exactly v_max (round-off must not put a breakpoint above it)
        v2, v3 = min(v2, v_max), v_max + 0.0
    p3 = p2 + (v2 + 0.5 * ap * tj) * tj - p1
    t1 = tj
    t2 = t1 + ta
    t3 = t2 + tj
    t4 = t3 + tv
    t5 = t4 + tj
    t6 = t5 + ta
    # the second half mirrors the first: p(T − τ) = D − p(τ), v(T − τ) = v(τ)
    return _new(
        Profile,
        (
            (0.0, t1, t2, t3, t4, t5, t6, t6 + tj),
            (0.0, p1, p2, p3, D - p3, D - p2, D - p1, D),
            (0.0, v1, v2, v3, v3, v2, v1, 0.0),
            (0.0, ap, ap, 0.0, 0.0, -ap, -ap, 0.0),
            (jj, 0.0, -jj, 0.0, -jj, 0.0, jj),
        ),
    )


def make_profile(law: Law, distance: float, v_max: float, a_max: float, j_max: float) -> Profile:
    """Dispatch on the law's name (see :data:`LAWS`)."""
    if law == "bang-bang":
        return bang_bang(distance, a_max)
    if law == "trapezoid":
        return trapezoid(distance, v_max, a_max)
    if law == "jerk":
        return jerk_limited(distance, v_max, a_max, j_max)
    raise InputError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
