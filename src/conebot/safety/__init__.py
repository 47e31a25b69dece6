"""Safety around the arm: exact distances, moving obstacles, contacts, speed and separation.

* :mod:`~conebot.safety.distance` — signed distances between capsules, spheres, boxes, planes;
* :mod:`~conebot.safety.obstacles` — people as moving spheres (specs, recorded tracks);
* :mod:`~conebot.safety.contacts` — the continuous-time contact check of a plan;
* :mod:`~conebot.safety.ssm` — speed-and-separation monitoring (ISO/TS 15066).
"""

from conebot.safety.contacts import Contact, ContactReport, check_collisions
from conebot.safety.obstacles import MovingSphere, constant_velocity, load_track_csv
from conebot.safety.ssm import SafePlan, SsmEvent, monitor_plan

__all__ = [
    "Contact",
    "ContactReport",
    "MovingSphere",
    "SafePlan",
    "SsmEvent",
    "check_collisions",
    "constant_velocity",
    "load_track_csv",
    "monitor_plan",
]
