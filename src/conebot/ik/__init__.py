"""Inverse kinematics of the level cone: closed form, numerical, closed-loop, compared.

* :mod:`~conebot.ik.closed_form` — every branch in closed form;
* :mod:`~conebot.ik.closed_form_batch` — the same for arrays of targets, compiled;
* :mod:`~conebot.ik.numeric` — Levenberg–Marquardt (single and batched) and the paper's method;
* :mod:`~conebot.ik.clik` — closed-loop IK along a Cartesian line, three integrators;
* :mod:`~conebot.ik.compare` — the methods side by side on random targets.
"""

from conebot.ik.closed_form import BRANCHES, ik, workspace_excess
from conebot.ik.closed_form_batch import IkBatch, ik_batch
from conebot.ik.numeric import IkNumericBatch, ik_numeric, ik_numeric_batch
from conebot.ik.solution import IkSolution

__all__ = [
    "BRANCHES",
    "IkBatch",
    "IkNumericBatch",
    "IkSolution",
    "ik",
    "ik_batch",
    "ik_numeric",
    "ik_numeric_batch",
    "workspace_excess",
]
