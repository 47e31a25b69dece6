"""The seed paper's own (mistaken) models, kept so conebot can show where its numbers came from.

Nothing else in conebot uses these: they exist to reproduce the paper's printed results
exactly and to make its errors visible (see ``docs/paper-errors.md``).

* :func:`paper_results_chain` — the planar table behind the "always singular" Jacobian.
* :func:`paper_ik_fk_chain` — the FK its numerical IK used: α1 passed through a *degree*
  cosine/sine although it was given in radians, so α1 = π/2 became 1.5708°, a nearly planar
  arm whose TCP can never leave z ≈ d1 (the printed T04's constants 0.0274 = sin(1.5708°)
  and 0.99962 = cos(1.5708°) give it away).
* :func:`paper_ik_jacobian_chain` — the Jacobian its numerical IK used: the symbolic table
  with α1 = 0 (planar), whose first two columns are identical, so pinv splits every step
  equally between q1 and q2 (hence its q1 = q2 = 0.7646).
* :func:`reproduce_paper_numeric_ik` — its loop on those models: best error 0.4005 m,
  q = (0.7646, 0.7646, 0.1528, −1.1213), then q4 overwritten and FK (0.347, 1.515, 1.023).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.dh import DHChain, DHRow, chain_fk, chain_jacobian
from conebot.ik import paper_level_q4, paper_loop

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


# ---------------------------------------------------------------------------------------------
# trajectory planning (paper errors 3 and 4)


def paper_trajplan(
    q0: float, qf: float, t0: float, alpha: float, interval: int
) -> tuple[FloatArray, FloatArray]:
    """The paper's ``trajplan``: one joint's bang-bang law sampled at ``2·interval`` points.

    Each joint gets its own switching time ts = √(|qf − q0| / α); the sample times are
    ``t0 + [linspace(0, ts, interval), linspace(ts, 2ts, interval)]``.
    """
    if qf == q0:
        return np.full(2 * interval, t0), np.full(2 * interval, q0)
    sign = 1.0 if qf > q0 else -1.0
    ts = math.sqrt(abs(qf - q0) / alpha)
    t1 = np.linspace(0.0, ts, interval)
    t2 = np.linspace(ts, 2 * ts, interval)
    pos1 = 0.5 * alpha * t1**2
    pos2 = -0.5 * alpha * t2**2 + 2 * alpha * ts * t2 - alpha * ts**2
    return t0 + np.concatenate([t1, t2]), q0 + sign * np.concatenate([pos1, pos2])


def paper_move(
    q_from: ArrayLike, q_to: ArrayLike, alpha: float, interval: int, gamma: float = PAPER_GAMMA
) -> tuple[FloatArray, FloatArray]:
    """The paper's ``full_traj`` for one move: joints planned separately, stacked by index.

    Returns the time vector the paper keeps (that of the *last* joint planned, joint 3) and
    the (4, 2·interval) joint samples, joint 4 from its level formula π/2 − γ − q2 − q3.
    Every joint's samples are thereby shown at joint 3's times (error 3).
    """
    a = check_array(q_from, 3, "q_from")
    b = check_array(q_to, 3, "q_to")
    traj = np.empty((4, 2 * interval))
    t = np.zeros(2 * interval)
    for i in range(3):
        t, traj[i] = paper_trajplan(float(a[i]), float(b[i]), 0.0, alpha, interval)
    traj[3] = math.pi / 2 - gamma - traj[1] - traj[2]
    return t, traj


def paper_joint4_peak_accel(q_from: ArrayLike, q_to: ArrayLike, alpha: float) -> float:
    """Peak |q̈4| [rad/s²] when each joint runs its own bang-bang law in real time.

    With q4 = const − q2 − q3 and both q2 and q3 accelerating at ±α at once, joint 4 sees up
    to 2α: the acceleration bound the paper imposes on every joint is broken (error 3).
    """
    a = check_array(q_from, 3, "q_from")
    b = check_array(q_to, 3, "q_to")
    ts = [math.sqrt(abs(float(b[i] - a[i])) / alpha) for i in (1, 2)]
    sg = [math.copysign(1.0, float(b[i] - a[i])) if b[i] != a[i] else 0.0 for i in (1, 2)]
    t = np.union1d(np.linspace(0, 2 * max(ts), 20001), [ts[0], ts[1], 2 * ts[0], 2 * ts[1]])

    def acc(k: int) -> FloatArray:
        return sg[k] * alpha * np.where(t < ts[k], 1.0, np.where(t < 2 * ts[k], -1.0, 0.0))

    return float(np.max(np.abs(acc(0) + acc(1))))


def paper_deceleration_text(t: ArrayLike, alpha: float, ts: float) -> FloatArray:
    """The deceleration law as printed in the paper's text: −αt²/2 + 2αt_s·t² − αt_s² (typo)."""
    ta = np.asarray(t, dtype=np.float64)
    return -alpha * ta**2 / 2 + 2 * alpha * ts * ta**2 - alpha * ts**2


def paper_deceleration_listing(t: ArrayLike, alpha: float, ts: float) -> FloatArray:
    """The deceleration law of the paper's MATLAB listing (correct): −αt²/2 + 2αt_s·t − αt_s²."""
    ta = np.asarray(t, dtype=np.float64)
    return -alpha * ta**2 / 2 + 2 * alpha * ts * ta - alpha * ts**2


# ---------------------------------------------------------------------------------------------
# collision detection (paper error 8)


@dataclass(frozen=True, slots=True)
class PaperCollisionDemo:
    """The paper's collision demo, its sampled verdicts beside the exact ones.

    Attributes:
        t: The paper's sample times (2·interval) [s].
        q: The paper's joint samples (2·interval, 4) [rad].
        centers: The sphere centre at each sample (2·interval, 3) [m].
        radius: Sphere radius [m].
        paper_hit: The paper's verdict per sample: a point at a link-segment start within r.
        exact_hit: Exact verdict per sample: the link segments (zero thickness, as in the
            paper) within r of the centre.
        exact_distance: Exact clearance per sample [m] (segment distance − r).
        continuous_intervals: Contact intervals of the continuous check, (start, end, link) [s].
    """

    t: FloatArray
    q: FloatArray
    centers: FloatArray
    radius: float
    paper_hit: np.ndarray
    exact_hit: np.ndarray
    exact_distance: FloatArray
    continuous_intervals: tuple[tuple[float, float, str], ...]

    @property
    def differing_samples(self) -> np.ndarray:
        """Indices where the paper's sampled verdict differs from the exact one."""
        return np.flatnonzero(self.paper_hit != self.exact_hit)


def paper_collision_demo(interval: int = 20, segments_per_link: int = 3) -> PaperCollisionDemo:
    """Reproduce the paper's demo: q (0, 0, 0) → (π/2, 0, π/2), q4 level, α = 10 °/s², a
    sphere of r = 0.25 m from (−1, 1, 2.5) to (0.5, 1, 2.5), checked the paper's way (points at
    the start of each of n + 1 = 4 pieces of every link, n = ``segments_per_link``) and exactly.
    """
    from conebot.arm import seed_arm
    from conebot.cell import Geometry, default_cell
    from conebot.collision import closest_on_segment
    from conebot.contacts import check_plan_collisions
    from conebot.kinematics import frames, level_configuration
    from conebot.obstacles import constant_velocity
    from conebot.planner import Plan, Segment
    from conebot.trajectory import plan_move

    arm = seed_arm()
    alpha = math.radians(10)
    t, traj = paper_move([0.0, 0.0, 0.0], [math.pi / 2, 0.0, math.pi / 2], alpha, interval)
    q = traj.T.copy()
    n = len(t)
    centers = np.linspace([-1.0, 1.0, 2.5], [0.5, 1.0, 2.5], n)
    r = 0.25
    F = frames(arm, q)[:, :, :3, 3]  # (n, 5, 3)
    a, b = F[:, :-1], F[:, 1:]
    frac = np.arange(segments_per_link + 1) / (segments_per_link + 1)
    pts = a[:, :, None, :] + frac[None, None, :, None] * (b - a)[:, :, None, :]
    paper_d = np.linalg.norm(pts - centers[:, None, None, :], axis=-1).min(axis=(1, 2))
    _, closest = closest_on_segment(centers[:, None, :], a, b)
    exact_d = np.linalg.norm(closest - centers[:, None, :], axis=-1).min(axis=1) - r
    # continuous: the same motion as one synchronized level move, the sphere linear in time
    qa = level_configuration(arm, [0.0, 0.0, 0.0])
    qb = level_configuration(arm, [math.pi / 2, 0.0, math.pi / 2])
    move = plan_move(qa, qb, arm.limits, "bang-bang")
    T = move.duration
    seg = Segment("move", 0.0, T, "start", "goal", "paper demo", qa, qb, move)
    plan = Plan((), "paper demo", "bang-bang", (seg,), (("start", qa), ("goal", qb)), T, 0.0, ())
    cell = replace(default_cell(), geometry=Geometry((0.0, 0.0, 0.0, 0.0), 0.0, (), None))
    sphere = constant_velocity("sphere", centers[0], centers[-1], r, 0.0, T)
    rep = check_plan_collisions(plan, cell, [sphere])
    spans = tuple((c.start_s, c.end_s, c.link) for c in rep.intervals if c.link != "cone")
    return PaperCollisionDemo(t, q, centers, r, paper_d < r, exact_d < 0, exact_d, spans)
