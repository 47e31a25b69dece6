"""The seed paper's own (mistaken) models, kept so conebot can show where its numbers came from.

Nothing else in conebot uses these: they exist to reproduce the paper's printed results
exactly and to make its errors visible (``docs/paper-errors.md``); the rest is in
:mod:`conebot.paper.trajectory` and :mod:`conebot.paper.collision`.

* :func:`paper_results_chain` — the planar table behind the "always singular" Jacobian.
* :func:`paper_ik_fk_chain` — the FK its numerical IK used: α1 passed through a *degree*
  cosine/sine although it was given in radians, so α1 = π/2 became 1.5708°, a nearly planar
  arm whose TCP can never leave z ≈ d1 (the printed T04's constants 0.0274 = sin(1.5708°)
  and 0.99962 = cos(1.5708°) give it away).
* :func:`paper_ik_jacobian_chain` — the Jacobian its numerical IK used: the symbolic table
  with α1 = 0 (planar), whose first two columns are identical, so pinv splits every step
  equally between q1 and q2 (hence its q1 = q2 = 0.7646).
* :func:`reproduce_paper_numeric_ik` — its loop on those models (best error 0.4005 m)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.ik.numeric import paper_level_q4, paper_loop
from conebot.model.dh import DHChain, DHRow, chain_fk, chain_jacobian

PAPER_GAMMA = math.pi / 4
PAPER_TARGET = (0.6, 0.6, 0.6)
"""The target of the paper's printed numerical-IK run (its 'chocolate' station) [m]."""


def paper_results_chain() -> DHChain:
    """The planar table behind the paper's Results-section "always singular" Jacobian.

    The paper evaluates its Jacobian on rows (θ, d, a, α) = (θ1, 1, 0, 0), (θ2, 0, 1, 0),
    (θ3 − 90° − γ, 0, 1, 0), (θ4, 0, 1, 0) with γ = 90°: α1 = 0 (not 90°) and no +90° on θ2.
    Every axis is parallel, so the arm is planar and its 6×4 Jacobian always has rank ≤ 3.
    Evaluate at q = (45°, 45°, 32°, 81°) to reproduce the printed matrix.
    """
    gamma = math.pi / 2
    return DHChain(
        (
            DHRow(a=0.0, alpha=0.0, d=1.0, theta=0.0),
            DHRow(a=1.0, alpha=0.0, d=0.0, theta=0.0),
            DHRow(a=1.0, alpha=0.0, d=0.0, theta=-math.pi / 2 - gamma),
            DHRow(a=1.0, alpha=0.0, d=0.0, theta=0.0),
        )
    )


def _seed_rows(alpha1: float) -> DHChain:
    g = PAPER_GAMMA
    return DHChain(
        (
            DHRow(a=0.0, alpha=alpha1, d=1.0, theta=0.0),
            DHRow(a=1.0, alpha=0.0, d=0.0, theta=math.pi / 2),
            DHRow(a=1.0, alpha=0.0, d=0.0, theta=-math.pi / 2 - g),
            DHRow(a=1.0, alpha=0.0, d=0.0, theta=0.0),
        )
    )


def paper_ik_fk_chain() -> DHChain:
    """The FK of the paper's numerical IK: α1 = π/2 read as degrees (1.5708°)."""
    return _seed_rows(math.radians(math.pi / 2))


def paper_ik_jacobian_chain() -> DHChain:
    """The Jacobian table of the paper's numerical IK: α1 = 0 (planar)."""
    return _seed_rows(0.0)


@dataclass(frozen=True, slots=True)
class PaperIkRun:
    """What the paper's numerical IK printed, recomputed.

    Attributes:
        q_loop: q when the loop stopped [rad] (paper: 0.7646, 0.7646, 0.1528, −1.1213).
        best_error_m: Best ‖e‖ the loop saw [m] (paper: 0.4005).
        iterations: Loop iterations.
        q_final: q after the paper's q4 overwrite (paper: q4 = −0.1320).
        tcp_final_paper_model: FK of q_final on the paper's model (paper: 0.347, 1.515, 1.023).
    """

    q_loop: FloatArray
    best_error_m: float
    iterations: int
    q_final: FloatArray
    tcp_final_paper_model: FloatArray


def reproduce_paper_numeric_ik(
    p: ArrayLike = PAPER_TARGET, q0: ArrayLike = (0.0, 0.0, 0.0, 0.0)
) -> PaperIkRun:
    """Run the paper's numerical IK on the paper's own (broken) models.

    Example:
        >>> run = reproduce_paper_numeric_ik()
        >>> round(run.best_error_m, 4), run.q_loop.round(4).tolist()
        (0.4005, [0.7646, 0.7646, 0.1528, -1.1213])
    """
    pa = check_array(p, 3, "p")
    qa = check_array(q0, 4, "q0")
    fk_chain, jac_chain = paper_ik_fk_chain(), paper_ik_jacobian_chain()
    q, best, it = paper_loop(
        lambda q: chain_fk(fk_chain, q)[:3, 3],
        lambda q: chain_jacobian(jac_chain, q)[:3, :],
        pa,
        qa,
    )
    qf = q.copy()
    qf[3] = paper_level_q4(PAPER_GAMMA, float(q[1]), float(q[2]))
    return PaperIkRun(q, best, it, qf, np.asarray(chain_fk(fk_chain, qf)[:3, 3]))
