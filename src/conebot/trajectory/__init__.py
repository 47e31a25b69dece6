"""Time laws for rest-to-rest motions and synchronized straight joint-space moves.

* :mod:`~conebot.trajectory.profile` — a 1-D piecewise-constant-jerk profile, evaluated
  analytically (position, velocity, acceleration, jerk) at any time, scalar or array;
* :mod:`~conebot.trajectory.laws` — minimum-time rest-to-rest laws: bang-bang (acceleration
  bound), trapezoid (velocity and acceleration), jerk-limited (seven phases, closed form);
* :mod:`~conebot.trajectory.move` — a straight joint-space move: all joints follow one
  shared law, so every linear relation between joints (the level cone) holds exactly;
* :mod:`~conebot.trajectory.plan` — a planned cycle: a timeline of moves and dwells
  (:class:`~conebot.trajectory.plan.Plan`, :class:`~conebot.trajectory.plan.Segment`) and
  the verifier's report it carries.
"""

from conebot.trajectory.laws import LAWS, Law, bang_bang, jerk_limited, make_profile, trapezoid
from conebot.trajectory.move import Move, plan_move
from conebot.trajectory.profile import Profile, evaluate

__all__ = [
    "LAWS",
    "Law",
    "Move",
    "Profile",
    "bang_bang",
    "evaluate",
    "jerk_limited",
    "make_profile",
    "plan_move",
    "trapezoid",
]
