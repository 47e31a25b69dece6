"""Singularity analysis of the level-cone task, done right (the paper's section, corrected).

The paper's "always singular" came from a Jacobian of a *different*, planar DH table
(:func:`conebot.paper.paper_results_chain`). With the real table the 6×4 geometric Jacobian has
rank 4 except where links 2 and 3 are collinear; the level-cone task (TCP position with link 4
level, q1..q3 free) has a square 3×3 Jacobian with ``det = −r·a2·a3·sin(q3 − π/2 − γ)``, ``r``
the TCP's signed radial coordinate: singular on the base axis and at the elbow (stretched or
folded). A 6×4 matrix is never square, so rank and the smallest singular value are the test.

Margin unit: metres, the smallest of ``|r|`` and the wrist centre's distance from the
stretched- and folded-elbow circles about joint 2. The derivation: ``docs/singularity.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.errors import InputError
from conebot.model.arm import Arm
from conebot.model.kinematics import jacobian, task_jacobian
from conebot.model.planar import tail_sums, wrap_angle

SINGULAR_TOL_M = 1e-9
"""A configuration whose margin is at most this [m] is classified as singular."""

SingularClass = Literal["none", "base-axis", "elbow-stretched", "elbow-folded"]
SINGULAR_CLASSES: tuple[SingularClass, ...] = (
    "none",
    "base-axis",
    "elbow-stretched",
    "elbow-folded",
)


def elbow_angle(arm: Arm, q3: ArrayLike) -> FloatArray:
    """Relative angle of link 3 to link 2, ``q3 − π/2 − γ`` wrapped to (−π, π] [rad].

    0 means stretched, ±π folded.
    """
    return wrap_angle(np.asarray(q3, dtype=np.float64) - np.pi / 2 - arm.gamma)


def _distances(arm: Arm, qt: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The three distances [m]: base axis, elbow stretched, elbow folded (see below)."""
    e = qt[..., 2] - np.pi / 2 - arm.gamma
    a2, a3 = arm.a2, arm.a3
    delta = abs(a2 - a3)
    cos2 = np.cos(e / 2) ** 2
    rho_w = np.sqrt(delta * delta + 4 * a2 * a3 * cos2)  # never the root of a negative
    stretched = 4 * a2 * a3 * np.sin(e / 2) ** 2 / (a2 + a3 + rho_w)
    den = rho_w + delta
    folded = np.divide(4 * a2 * a3 * cos2, den, out=np.zeros_like(den), where=den > 0)
    return np.abs(level_radial(arm, qt)), stretched, folded


def singular_distances(arm: Arm, q_task: ArrayLike) -> FloatArray:
    """Distances [m] to the three singular sets, shape (..., 3): base axis, stretched, folded.

    Args:
        arm: The arm.
        q_task: Independent joints (q1, q2, q3) of shape (..., 3) [rad]; q4 is level.

    The elbow distances use cancellation-free forms
    ``a2 + a3 − ρ = 4·a2·a3·sin²(e/2) / (a2 + a3 + ρ)`` and
    ``ρ − |a2 − a3| = 4·a2·a3·cos²(e/2) / (ρ + |a2 − a3|)``, with ρ the wrist distance
    from joint 2 and e the elbow angle.
    """
    return np.stack(_distances(arm, check_array(q_task, 3, "q_task")), axis=-1)


def singularity_margin(arm: Arm, q_task: ArrayLike) -> FloatArray:
    """Distance [m] to the nearest singular set of the level-cone task, shape (...,).

    Example:
        >>> from conebot import seed_arm
        >>> round(float(singularity_margin(seed_arm(), [0.0, 0.0, 0.0])), 6)
        0.765367
    """
    r, stretched, folded = _distances(arm, check_array(q_task, 3, "q_task"))
    m: FloatArray = np.minimum(np.minimum(r, stretched), folded)
    return m


def level_radial(arm: Arm, q_task: ArrayLike) -> FloatArray:
    """Signed radial coordinate r [m] of the level TCP along (cos q1, sin q1), shape (...,)."""
    qt = np.asarray(q_task, dtype=np.float64)
    p3 = qt[..., 1] + qt[..., 2] - arm.gamma
    one = np.ones_like(p3)  # link 4 level: cos φ4 = 1, sin φ4 = 0
    c2, s2 = -np.sin(qt[..., 1]), np.cos(qt[..., 1])
    r: FloatArray = tail_sums(arm, c2, s2, np.cos(p3), np.sin(p3), one, 0.0 * one)[0]
    return r


def task_det_closed_form(arm: Arm, q_task: ArrayLike) -> FloatArray:
    """``−r·a2·a3·sin(q3 − π/2 − γ)`` for q_task of shape (..., 3), r signed radial [m]."""
    qt = check_array(q_task, 3, "q_task")
    r = level_radial(arm, qt)
    return -r * arm.a2 * arm.a3 * np.sin(qt[..., 2] - np.pi / 2 - arm.gamma)


@dataclass(frozen=True, slots=True)
class SingularityReport:
    """Singularity report for one configuration.

    The 6×4 quantities use q as given; the task quantities use (q1, q2, q3) with q4
    replaced by the level-cone value.

    Attributes:
        q: The configuration analysed [rad].
        singular_values: Singular values of the 6×4 geometric Jacobian, descending.
        rank: Numerical rank of the 6×4 Jacobian (numpy's default tolerance).
        condition_number: σ_max/σ_min of the 6×4 Jacobian (inf at rank < 4).
        manipulability: ``sqrt(det(JᵀJ))`` of the 6×4 Jacobian (product of σ).
        task_det: Determinant of the 3×3 level-cone task Jacobian [m³].
        task_det_closed_form: ``−r·a2·a3·sin(q3 − π/2 − γ)`` [m³].
        task_condition_number: Condition number of the task Jacobian (inf when singular).
        radial_m: Signed radial coordinate r of the level TCP [m].
        elbow_angle: ``q3 − π/2 − γ`` wrapped [rad]; 0 stretched, ±π folded.
        distances_m: Distances to (base axis, elbow stretched, elbow folded) [m].
        margin_m: Smallest of ``distances_m`` [m].
        classification: ``none`` or the nearest singular set when margin ≤ tolerance.
    """

    q: tuple[float, ...]
    singular_values: tuple[float, ...]
    rank: int
    condition_number: float
    manipulability: float
    task_det: float
    task_det_closed_form: float
    task_condition_number: float
    radial_m: float
    elbow_angle: float
    distances_m: tuple[float, float, float]
    margin_m: float
    classification: SingularClass


def singularity_report(arm: Arm, q: ArrayLike, tol: float = SINGULAR_TOL_M) -> SingularityReport:
    """Analyse one configuration.

    Args:
        arm: The arm.
        q: Joint angles of shape (4,) [rad].
        tol: Margin [m] at or below which the configuration is classified singular.

    Example:
        >>> import math
        >>> from conebot import seed_arm
        >>> arm = seed_arm()
        >>> singularity_report(arm, [0.3, 0.2, math.pi / 2 + arm.gamma, 0]).classification
        'elbow-stretched'
    """
    qa = check_array(q, 4, "q")
    if qa.ndim != 1:
        raise InputError(f"q must have shape (4,), got {qa.shape}")
    J = jacobian(arm, qa)
    sv = np.linalg.svd(J, compute_uv=False)
    rank = int(np.linalg.matrix_rank(J))
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 and rank == 4 else math.inf
    qt = qa[:3]
    Jt = task_jacobian(arm, qt)
    tsv = np.linalg.svd(Jt, compute_uv=False)
    tcond = float(tsv[0] / tsv[-1]) if tsv[-1] > tsv[0] * 1e-15 else math.inf
    dist = singular_distances(arm, qt)
    margin = float(dist.min())
    cls: SingularClass = "none"
    if margin <= tol:
        cls = SINGULAR_CLASSES[1 + int(np.argmin(dist))]
    r = float(level_radial(arm, qt))
    return SingularityReport(
        q=tuple(float(v) for v in qa),
        singular_values=tuple(float(v) for v in sv),
        rank=rank,
        condition_number=cond,
        manipulability=float(np.prod(sv)),
        task_det=float(np.linalg.det(Jt)),
        task_det_closed_form=float(task_det_closed_form(arm, qt)),
        task_condition_number=tcond,
        radial_m=r,
        elbow_angle=float(elbow_angle(arm, qt[2])),
        distances_m=(float(dist[0]), float(dist[1]), float(dist[2])),
        margin_m=margin,
        classification=cls,
    )
