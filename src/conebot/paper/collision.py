"""The paper's collision demo (error 8): points sampled on the links beside exact distances.

The paper checks the distance from a sphere to a few points at the start of pieces of each
link, at its trajectory samples only; conebot's exact capsule distances and continuous-time
check (:mod:`conebot.collision.contacts`) are what it meant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.contacts import check_collisions
from conebot.config import default_cell
from conebot.model.arm import seed_arm
from conebot.model.cell import Geometry
from conebot.model.kinematics import frames, level_configuration
from conebot.model.segment_distance import closest_on_segment
from conebot.paper.trajectory import paper_move
from conebot.safety.obstacles import constant_velocity
from conebot.trajectory import plan_move
from conebot.trajectory.plan import Plan, Segment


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
    rep = check_collisions(plan, cell, [sphere])
    spans = tuple((c.start_s, c.end_s, c.link) for c in rep.intervals if c.link != "cone")
    return PaperCollisionDemo(t, q, centers, r, paper_d < r, exact_d < 0, exact_d, spans)
