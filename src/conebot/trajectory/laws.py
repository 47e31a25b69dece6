"""Minimum-time rest-to-rest laws for a distance D ≥ 0 under symmetric bounds.

* :func:`bang_bang` — acceleration bound only (the paper's law): accelerate at +a for
  t_s = √(D/a), then decelerate at −a; T = 2√(D/a). (The paper's text has the deceleration
  law as "2αt_s t²"; the right law is θ(t) = −αt²/2 + 2αt_s·t − αt_s².)
* :func:`trapezoid` — velocity and acceleration bounds: the bang-bang law capped at v.
* :func:`jerk_limited` — velocity, acceleration and jerk bounds, time-optimal, computed by
  ruckig (which with ``max_jerk = inf`` reproduces the bang-bang law exactly).
"""

from __future__ import annotations

import math
import threading
from typing import Any, Literal

from conebot.errors import InputError
from conebot.trajectory.profile import Profile, from_pieces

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
        (0.0, ts, ts + ts), (0.0, 0.5 * distance, distance), (0.0, a_max * ts, 0.0),
        (a_max, -a_max, -a_max), (0.0, 0.0),
    )  # fmt: skip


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
        (0.0, ta, ta + cruise, ta + cruise + ta), (0.0, d_acc, distance - d_acc, distance),
        (0.0, v_max, v_max, 0.0), (a_max, 0.0, -a_max, -a_max), (0.0, 0.0, 0.0),
    )  # fmt: skip


def jerk_limited(distance: float, v_max: float, a_max: float, j_max: float) -> Profile:
    """Time-optimal rest-to-rest profile under velocity, acceleration and jerk bounds (ruckig).

    ``v_max`` and ``j_max`` may be inf; with ``j_max = inf`` this is the bang-bang (or
    trapezoid) law.
    """
    _check(distance, v_max=v_max, a_max=a_max, j_max=j_max)
    if distance == 0.0:
        return from_pieces((0.0,), (0.0,), (0.0,))
    otg, inp, traj, ok = _ruckig()
    inp.target_position = [distance]
    inp.max_velocity = [v_max]
    inp.max_acceleration = [a_max]
    inp.max_jerk = [j_max]
    result = otg.calculate(inp, traj)
    if result not in ok:
        raise InputError(f"ruckig could not plan distance {distance} ({result})")
    prof = traj.profiles[0][0]
    return from_pieces(prof.t, prof.j, prof.a[:7])


_RUCKIG = threading.local()


def _ruckig() -> tuple[Any, Any, Any, tuple[Any, ...]]:
    """One reusable ruckig solver per thread (building them costs more than solving)."""
    if not hasattr(_RUCKIG, "objects"):
        from ruckig import InputParameter, Result, Ruckig, Trajectory

        inp = InputParameter(1)
        inp.current_position = [0.0]
        _RUCKIG.objects = (Ruckig(1), inp, Trajectory(1), (Result.Working, Result.Finished))
    return _RUCKIG.objects  # type: ignore[no-any-return]


def make_profile(law: Law, distance: float, v_max: float, a_max: float, j_max: float) -> Profile:
    """Dispatch on the law's name (see :data:`LAWS`)."""
    if law == "bang-bang":
        return bang_bang(distance, a_max)
    if law == "trapezoid":
        return trapezoid(distance, v_max, a_max)
    if law == "jerk":
        return jerk_limited(distance, v_max, a_max, j_max)
    raise InputError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
