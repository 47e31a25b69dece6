"""Orders become plans: the planner and the verifier. Re-exported here: the cell they plan on
(:class:`Cell`, data of :mod:`conebot.model.cell`), the plan types (:class:`Plan`,
:class:`Segment`, :class:`VerificationReport`, of :mod:`conebot.trajectory.plan`) and the
contact check (:func:`check_collisions`, of :mod:`conebot.collision`).

* :mod:`~conebot.planning.planner` — :func:`plan_order`, minimum-time, verified;
* :mod:`~conebot.planning.roadmap` — the lattice search where no other way serves a leg;
* :mod:`~conebot.planning.critical_times` — where a plan's motion must be evaluated;
* :mod:`~conebot.planning.margin_proof` — the singularity margin, proven on every move;
* :mod:`~conebot.planning.verify` — :func:`verify_plan`, the independent check.
"""

from conebot.collision.contacts import Contact, ContactReport, check_collisions
from conebot.model.cell import Cell, Geometry, SsmParams, Station, parse_order
from conebot.planning.planner import all_orders, default_law, plan_order
from conebot.planning.stops import route
from conebot.planning.verify import verify_plan
from conebot.trajectory.plan import Plan, Segment, VerificationReport

__all__ = [
    "Cell",
    "Contact",
    "ContactReport",
    "Geometry",
    "Plan",
    "Segment",
    "SsmParams",
    "Station",
    "VerificationReport",
    "all_orders",
    "check_collisions",
    "default_law",
    "parse_order",
    "plan_order",
    "route",
    "verify_plan",
]
