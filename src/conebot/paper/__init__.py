"""The seed paper's own (mistaken) models and runs, reproduced so its numbers can be traced.

Reachable as ``conebot.paper`` only (the top-level API holds none of it). See
``docs/paper-errors.md`` for what each reproduces and what conebot does instead.

* :mod:`~conebot.paper.kinematics` — the planar "always singular" table; the numerical-IK run;
* :mod:`~conebot.paper.trajectory` — unsynchronized joint planning; the deceleration typo;
* :mod:`~conebot.paper.collision` — the sampled collision demo beside the exact one.
"""

from conebot.paper.collision import PaperCollisionDemo, paper_collision_demo
from conebot.paper.kinematics import (
    PAPER_GAMMA,
    PAPER_TARGET,
    PaperIkRun,
    paper_ik_fk_chain,
    paper_ik_jacobian_chain,
    paper_results_chain,
    reproduce_paper_numeric_ik,
)
from conebot.paper.trajectory import (
    paper_deceleration_listing,
    paper_deceleration_text,
    paper_joint4_peak_accel,
    paper_move,
    paper_trajplan,
)

__all__ = [
    "PAPER_GAMMA",
    "PAPER_TARGET",
    "PaperCollisionDemo",
    "PaperIkRun",
    "paper_collision_demo",
    "paper_deceleration_listing",
    "paper_deceleration_text",
    "paper_ik_fk_chain",
    "paper_ik_jacobian_chain",
    "paper_joint4_peak_accel",
    "paper_move",
    "paper_results_chain",
    "paper_trajplan",
    "reproduce_paper_numeric_ik",
]
