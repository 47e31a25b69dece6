"""One scenario of the safety sweep: draw the people, monitor the cycle, check the outcome.

The check is independent of the monitor's internals: the true tracks (not the measured ones
the monitor saw), its own capsule–sphere distances and its own evaluation of the plan at the
ticks; the *definition* of S_p — its kernel, the point-speed bound and β — is the monitor's,
called, not copied. What is counted and why: docs/collision.md, "The safety sweep".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.speeds import robot_speed_bound
from conebot.errors import InfeasibleError
from conebot.model.cell import Cell, SsmParams
from conebot.model.distance import capsule_sphere_distance
from conebot.model.kinematics import tcp_position
from conebot.model.shapes import MovingSphere, link_capsules
from conebot.planning.protective import braking_rates, protective_distances
from conebot.safety.safe_plan import SafePlan
from conebot.safety.ssm import monitor_plan, protective_distance
from conebot.sweep.crowd import PeopleModel, Person, draw_people, entry_radius
from conebot.trajectory.plan import Plan

VIOLATION_TOL_M = 1e-6
"""A margin below −1 µm is a violation (the monitor's own arithmetic is exact to ~1e-12 m)."""


@dataclass(frozen=True, slots=True)
class ScenarioResult:
    """What one scenario measured (one CSV row; lengths in m, times in s).

    Attributes:
        index: Scenario number i (its seed is ``SeedSequence(seed).spawn(N)[i]``).
        order: The order, flavors separated by spaces.
        people: K.
        planned_cycle_s: Cycle time without people.
        cycle_s: Monitored cycle time (a lower bound when blocked).
        delay_s: ``cycle_s − planned_cycle_s``.
        stops: Protective-stop episodes (:meth:`~conebot.safety.safe_plan.SafePlan.stop_episodes`:
            a creeping arm that stops, resumes and stops again within a second is one).
        stop_events: The monitor's stop events (each stop of such a creeping arm).
        stopped_s: Time the arm stood still inside a move (held by the monitor) [s].
        slowdowns: Slow-downs.
        blocked: People kept the arm waiting longer than ``ssm.max_wait_s``.
        min_margin_m: min over moving ticks and people of (true separation − S_p); inf when
            nobody was present while the arm moved.
        min_monitor_margin_m: The same against the measured tracks (the monitor's invariant).
        min_separation_m: Smallest true separation at any tick (moving or not).
        contacts_moving: Ticks with a true separation < 0 while the arm moves.
        contacts_standing: Ticks with a true separation < 0 while the arm stands.
        stop_points: Cone (TCP) position at each stop episode's first stop, ((x, y, z), …).
    """

    index: int
    order: str
    people: int
    planned_cycle_s: float
    cycle_s: float
    delay_s: float
    stops: int
    stop_events: int
    stopped_s: float
    slowdowns: int
    blocked: bool
    min_margin_m: float
    min_monitor_margin_m: float
    min_separation_m: float
    contacts_moving: int
    contacts_standing: int
    stop_points: tuple[tuple[float, float, float], ...]

    @property
    def violation(self) -> bool:
        """Separation below S_p while moving, or a contact while moving."""
        return self.min_margin_m < -VIOLATION_TOL_M or self.contacts_moving > 0

    def row(self) -> dict[str, Any]:
        """The CSV row (stop points as a count; they are in the JSON summary)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "stop_points"}
        out["violation"] = self.violation
        return out


def arm_distances(
    cell: Cell, q: FloatArray, spheres: list[MovingSphere], t: FloatArray
) -> FloatArray:
    """Distance of the arm at configurations q (N, 4) to each sphere at times t (N,): (N, K)
    [m], inf where a sphere is absent."""
    seg, cone = link_capsules(cell.arm, q)
    g = cell.geometry
    a = np.concatenate([seg[:, :, 0], cone[:, None]], axis=1)  # (N, 5, 3)
    b = np.concatenate([seg[:, :, 1], cone[:, None]], axis=1)
    r = np.array([*g.link_radius, g.cone_radius])
    out = np.full((len(t), len(spheres)), math.inf)
    for k, s in enumerate(spheres):
        on = s.active(t)
        if not on.any():
            continue
        c = s.position(t[on])[:, None, :]
        D = capsule_sphere_distance(a[on], b[on], r[None, :], c, s.radius)
        out[on, k] = D.min(axis=1)
    return out


def check_scenario(
    safe: SafePlan, cell: Cell, people: list[Person], params: SsmParams
) -> dict[str, Any]:
    """Margins and contacts of a monitored cycle against the true and the measured people."""
    plan = safe.plan
    t, sigma, rate = safe.t, safe.sigma, safe.rate
    q, qd = plan.evaluate(sigma)[:2]
    moving = (rate > 0) & (np.max(np.abs(qd), axis=1) > 0)
    true_d = arm_distances(cell, q, [p.true for p in people], t)
    meas_d = arm_distances(cell, q, [p.measured for p in people], t)
    _, vb = robot_speed_bound(cell, plan)
    beta = braking_rates(plan, cell, params)
    k = plan.segment_index(sigma)
    # S_p of each measured person at each moving tick, as the monitor saw them
    i, j = np.nonzero(np.isfinite(meas_d) & moving[:, None])
    own = np.array([p.measured.max_speed for p in people])
    sp = protective_distances(params, meas_d[i, j], rate[i], vb[k[i]], beta[k[i]], own[j])
    margin = float(np.min(true_d[i, j] - sp, initial=math.inf))
    monitor_margin = float(np.min(meas_d[i, j] - sp, initial=math.inf))
    near = true_d.min(axis=1) if people else np.full(len(t), math.inf)
    in_move = np.array([plan.segments[j].move is not None for j in k]) & (sigma < plan.cycle_time_s)
    dt = np.diff(t, append=t[-1])
    return {
        "stopped_s": float(np.sum(dt[in_move & (rate == 0)])),
        "min_margin_m": margin,
        "min_monitor_margin_m": monitor_margin,
        "min_separation_m": float(near.min()) if len(near) else math.inf,
        "contacts_moving": int(np.sum((near < 0) & moving)),
        "contacts_standing": int(np.sum((near < 0) & ~moving)),
    }


def scenario_entry_radius(cell: Cell, plan: Plan, params: SsmParams, model: PeopleModel) -> float:
    """Where people enter for this plan [m]: :func:`~conebot.sweep.crowd.entry_radius` with
    the plan's largest S_p (full rate, the fastest person the model draws, on every move)."""
    _, vb = robot_speed_bound(cell, plan)
    beta = braking_rates(plan, cell, params)
    v_fast = model.approach_speed_mps[1]
    sp = [
        protective_distance(params, 0.0, 1.0, float(v), float(b), v_fast)
        for v, b in zip(vb, beta, strict=True)
        if math.isfinite(b)
    ]
    vh = max(
        params.human_speed_near_mps, params.human_speed_mps, v_fast + params.speed_uncertainty_mps
    )
    tick = (vh + float(np.max(vb, initial=0.0))) * params.tick_s
    return entry_radius(cell, model, max(sp, default=0.0), tick)


def run_scenario(
    cell: Cell,
    plan: Plan,
    seed: np.random.SeedSequence,
    k: int,
    index: int,
    model: PeopleModel | None = None,
    params: SsmParams | None = None,
) -> tuple[ScenarioResult, list[Person], SafePlan]:
    """One scenario: draw K people from ``seed``, monitor the cycle, check it.

    Args:
        cell: The cell.
        plan: The order's plan on it.
        seed: The scenario's seed sequence.
        k: Number of people (≥ 0).
        index: The scenario's number (reported).
        model: People distributions (default :class:`PeopleModel`).
        params: SSM parameters (default: the cell's).

    Returns:
        The result, the people drawn and the monitored plan (partial when blocked).
    """
    p = params if params is not None else cell.ssm
    m = model if model is not None else PeopleModel()
    rng = np.random.default_rng(seed)
    ring, R = scenario_entry_radius(cell, plan, p, m), p.sensing_range_m
    if math.isfinite(R):  # unseen until within the sensor's range (issue 27)
        ring = max(ring, entry_radius(cell, m, R))
    people = draw_people(rng, cell, plan.cycle_time_s, k, m, ring, p.entry_zones)
    blocked = False
    try:
        safe = monitor_plan(plan, cell, [x.measured for x in people], p, seen_within_m=R)
    except InfeasibleError as exc:
        if not isinstance(exc.report, SafePlan):
            raise
        safe, blocked = exc.report, True
    checks = check_scenario(safe, cell, people, p)
    stops = safe.stop_episodes()
    at = plan.evaluate(np.array([e.plan_time_s for e in stops]))[0].reshape(-1, 4)
    points = tuple(tuple(float(v) for v in tcp_position(cell.arm, q)) for q in at)
    res = ScenarioResult(
        index=index,
        order=" ".join(plan.order),
        people=k,
        planned_cycle_s=plan.cycle_time_s,
        cycle_s=safe.cycle_time_s,
        delay_s=safe.cycle_time_s - plan.cycle_time_s,
        stops=len(stops),
        stop_events=sum(e.kind == "stop" for e in safe.events),
        slowdowns=sum(e.kind == "slowdown" for e in safe.events),
        blocked=blocked,
        stop_points=points,  # type: ignore[arg-type]
        **checks,
    )
    return res, people, safe
