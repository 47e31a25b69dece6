"""Whether the arm touches anything: the continuous-time contact check of a plan, and its parts.

* :mod:`~conebot.collision.pairs` — the pairs checked (each shape of the arm against the people,
  the boxes, the floor and the arm itself) and their signed distances;
* :mod:`~conebot.collision.speeds` — how fast the arm's points and each pair's distance can move
  on each plan segment;
* :mod:`~conebot.collision.discontinuities` — where a hand-built plan's configuration jumps, and
  how far a distance can jump with it;
* :mod:`~conebot.collision.contacts` — :func:`check_collisions`, the check and its proof;
* :mod:`~conebot.collision.screen` — the check's sample grid, evaluated only where it matters;
* :mod:`~conebot.collision.clearance` — what each pair must keep (the cell's clearance, relaxed
  near a station);
* :mod:`~conebot.collision.apart` — proof that a pair never touches within the joint limits.
"""

from conebot.collision.clearance import Clearance
from conebot.collision.contacts import Contact, ContactReport, check_collisions

__all__ = ["Clearance", "Contact", "ContactReport", "check_collisions"]
