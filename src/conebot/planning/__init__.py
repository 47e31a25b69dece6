"""Orders become plans: the plan types, the planner and the verifier (the cell they plan on,
:class:`Cell`, is data of :mod:`conebot.model.cell`, re-exported here).

* :mod:`~conebot.planning.plan` — :class:`Plan`, :class:`Segment`, :class:`VerificationReport`;
* :mod:`~conebot.planning.planner` — :func:`plan_order`, minimum-time, verified;
* :mod:`~conebot.planning.roadmap` — the lattice search where no other way serves a leg;
* :mod:`~conebot.planning.contacts` — the continuous-time contact check of a plan;
* :mod:`~conebot.planning.verify` — :func:`verify_plan`, the independent check.
"""

from conebot.model.cell import Cell, Geometry, SsmParams, Station, parse_order
from conebot.planning.contacts import Contact, ContactReport, check_collisions
from conebot.planning.plan import Plan, Segment, VerificationReport, route
from conebot.planning.planner import all_orders, default_law, plan_order
from conebot.planning.verify import verify_plan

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
