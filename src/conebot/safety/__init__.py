"""Safety around people: who is where (spheres from specs and tracks) and speed and separation.

* :mod:`~conebot.safety.obstacles` — people as moving spheres: constant velocity, sphere specs,
  recorded tracks;
* :mod:`~conebot.safety.ssm` — speed-and-separation monitoring (ISO/TS 15066).

The geometry (shapes, exact distances) is in :mod:`conebot.model`; the continuous-time contact
check of a plan in :mod:`conebot.collision.contacts`.
"""

from conebot.safety.obstacles import constant_velocity, load_track_csv, parse_sphere_spec
from conebot.safety.safe_plan import SafePlan, SsmEvent
from conebot.safety.ssm import monitor_plan

__all__ = [
    "SafePlan",
    "SsmEvent",
    "constant_velocity",
    "load_track_csv",
    "monitor_plan",
    "parse_sphere_spec",
]
