"""Monte-Carlo safety sweep: thousands of seeded people scenarios through the SSM monitor.

Scenario i draws K people (:mod:`conebot.sweep.crowd`) from ``SeedSequence(seed).spawn(N)[i]``,
gives the monitor (:func:`conebot.safety.monitor_plan`) their *measured* tracks and then
checks the result against the *true* people, independently of the monitor's internals:

* at every tick where the arm moves (rate > 0 and the plan's q̇ ≠ 0), for every person, the
  true separation (exact capsule–sphere distance of the links and the cone) minus that
  person's protective distance S_p (:func:`conebot.planning.protective.protective_distances`,
  with the move's point-speed bound and its braking rate β from
  :func:`conebot.planning.protective.braking_rates`): its minimum is the scenario's **margin**;
  below −:data:`VIOLATION_TOL_M` it is a **violation**;
* a true distance < 0 while the arm moves is a **contact** (also a violation); touching a
  standing arm is counted apart (a person may walk into a stopped arm);
* the delay, the protective stops and where the cone was at each stop; a cycle that people
  block longer than ``ssm.max_wait_s`` is **blocked** (its delay is then a lower bound).

What is independent is the *outcome*: the true tracks (not the measured ones the monitor
saw), the sweep's own distance routine and its own evaluation of the plan at the ticks.
The *definition* of S_p — its kernel, the point-speed bound and β — is the monitor's, called,
not copied: a second copy of β once drifted (issue 26: it read ṡ_peak at the law's
breakpoints only, 5.49702631 instead of 5.49700788 1/s, and so certified the monitor with a
smaller S_p than the monitor keeps). tests/sweep re-derive β from its definition apart.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.speeds import robot_speed_bound
from conebot.errors import InfeasibleError, InputError
from conebot.model.cell import Cell, SsmParams
from conebot.model.distance import capsule_sphere_distance
from conebot.model.kinematics import tcp_position
from conebot.model.shapes import MovingSphere, link_capsules
from conebot.planning.protective import braking_rates, protective_distances
from conebot.safety.ssm import SafePlan, monitor_plan, protective_distance
from conebot.sweep.crowd import PeopleModel, Person, draw_people, entry_radius
from conebot.sweep.execution import (
    Interrupted,
    Runner,
    chunks,
    collect,
    run_tasks,
    scenario_seeds,
)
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
        stops: Protective-stop episodes (:meth:`~conebot.safety.ssm.SafePlan.stop_episodes`:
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


def arm_distances(cell: Cell, q: FloatArray, spheres: list[MovingSphere], t: FloatArray
                  ) -> FloatArray:  # fmt: skip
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


def check_scenario(safe: SafePlan, cell: Cell, people: list[Person], params: SsmParams
                   ) -> dict[str, Any]:  # fmt: skip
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


def scenario_entry_radius(cell: Cell, plan: Plan, params: SsmParams, model: PeopleModel
                          ) -> float:  # fmt: skip
    """Where people enter for this plan [m]: :func:`~conebot.sweep.crowd.entry_radius` with
    the plan's largest S_p (full rate, the fastest person the model draws, on every move)."""
    _, vb = robot_speed_bound(cell, plan)
    beta = braking_rates(plan, cell, params)
    v_fast = model.approach_speed_mps[1]
    sp = [protective_distance(params, 0.0, 1.0, float(v), float(b), v_fast)
          for v, b in zip(vb, beta, strict=True) if math.isfinite(b)]  # fmt: skip
    vh = max(params.human_speed_near_mps, params.human_speed_mps,
             v_fast + params.speed_uncertainty_mps)  # fmt: skip
    tick = (vh + float(np.max(vb, initial=0.0))) * params.tick_s
    return entry_radius(cell, model, max(sp, default=0.0), tick)


def run_scenario(cell: Cell, plan: Plan, seed: np.random.SeedSequence, k: int, index: int,
                 model: PeopleModel | None = None, params: SsmParams | None = None
                 ) -> tuple[ScenarioResult, list[Person], SafePlan]:  # fmt: skip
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
        index=index, order=" ".join(plan.order), people=k,
        planned_cycle_s=plan.cycle_time_s, cycle_s=safe.cycle_time_s,
        delay_s=safe.cycle_time_s - plan.cycle_time_s, stops=len(stops),
        stop_events=sum(e.kind == "stop" for e in safe.events),
        slowdowns=sum(e.kind == "slowdown" for e in safe.events), blocked=blocked,
        stop_points=points,  # type: ignore[arg-type]
        **checks,
    )  # fmt: skip
    return res, people, safe


@dataclass(frozen=True, slots=True)
class SafetyTask:
    """A chunk of scenarios for one worker: everything it needs travels with it."""

    cell: Cell
    plans: tuple[Plan, ...]
    k: int
    indices: tuple[int, ...]
    seeds: tuple[np.random.SeedSequence, ...]
    model: PeopleModel
    params: SsmParams


def safety_chunk(task: SafetyTask) -> list[ScenarioResult]:
    """Run a chunk (module level, so executors can send it): scenario i uses plan i mod n."""
    n = len(task.plans)
    return [run_scenario(task.cell, task.plans[i % n], s, task.k, i, task.model, task.params)[0]
            for i, s in zip(task.indices, task.seeds, strict=True)]  # fmt: skip


def summarize(results: list[ScenarioResult]) -> dict[str, Any]:
    """Percentiles and totals of a sweep (the finished scenarios only)."""
    if not results:
        return {"scenarios": 0}
    delay = np.array([r.delay_s for r in results])
    stops = np.array([r.stops for r in results])
    margin = np.array([r.min_margin_m for r in results])
    planned = sum(r.planned_cycle_s for r in results)
    real = sum(r.cycle_s for r in results)
    pct = (50, 90, 99)
    finite = margin[np.isfinite(margin)]
    return {
        "scenarios": len(results),
        "violations": [r.index for r in results if r.violation],
        "blocked": [r.index for r in results if r.blocked],
        "delay_s": {"mean": float(delay.mean()), "max": float(delay.max()),
                    **{f"p{p}": float(np.percentile(delay, p)) for p in pct}},
        "stops_per_cycle": {"mean": float(stops.mean()), "max": int(stops.max()),
                            "p50": float(np.percentile(stops, 50)),
                            "cycles_with_a_stop": float(np.mean(stops > 0))},
        "stopped_s_per_cycle": float(np.mean([r.stopped_s for r in results])),
        "min_margin_m": float(finite.min()) if finite.size else None,
        "margin_m_p1": float(np.percentile(finite, 1)) if finite.size else None,
        "min_separation_m": float(min(r.min_separation_m for r in results)),
        "contacts_moving": int(sum(r.contacts_moving for r in results)),
        "scenarios_touching_a_standing_arm": int(sum(r.contacts_standing > 0 for r in results)),
        "orders_per_hour_without_people": 3600.0 * len(results) / planned,
        "orders_per_hour_with_people": 3600.0 * len(results) / real,
    }  # fmt: skip


def plan_task(task: tuple[Cell, tuple[str, ...]]) -> Plan:
    """Plan one order (module level, so executors can send it)."""
    from conebot.planning.planner import plan_order

    cell, order = task
    return plan_order(order, cell)


def plan_orders(cell: Cell, orders: list[tuple[str, ...]], runner: Runner | None = None,
                on_done: Callable[[int], None] | None = None) -> list[Plan]:  # fmt: skip
    """Plan (and verify) every order, on the runner; in the orders' order."""
    out: list[Plan] = collect(run_tasks(plan_task, [(cell, o) for o in orders], runner),
                              len(orders), on_done)  # fmt: skip
    return out


CHUNK = 4
"""Fewest scenarios per task (enough to amortise sending a task)."""
MAX_CHUNK = 50
"""Most scenarios per task (~1 s of work: progress and Ctrl-C stay responsive)."""


def chunk_size(n: int, workers: int) -> int:
    """Scenarios per task for N scenarios on W workers: about eight tasks per worker (each task
    costs a Dask worker ~25 ms to receive and run), within [:data:`CHUNK`, :data:`MAX_CHUNK`].

    Example:
        >>> chunk_size(400, 2), chunk_size(10, 2), chunk_size(100_000, 2)
        (25, 4, 50)
    """
    return max(CHUNK, min(MAX_CHUNK, -(-n // (8 * max(1, workers)))))


@dataclass(frozen=True, slots=True)
class SafetySweep:
    """A finished (or interrupted) sweep.

    Attributes:
        plans: The plan of each order swept (scenario i uses ``plans[i % len(plans)]``).
        results: One per scenario, None where it did not finish (Ctrl-C).
        seed: The root seed.
        people: K.
    """

    plans: tuple[Plan, ...]
    results: tuple[ScenarioResult | None, ...]
    seed: int
    people: int

    @property
    def done(self) -> list[ScenarioResult]:
        """The finished scenarios, in index order."""
        return [r for r in self.results if r is not None]


def safety_sweep(cell: Cell, plans: list[Plan], n: int, k: int, seed: int = 0,
                 runner: Runner | None = None, model: PeopleModel | None = None,
                 params: SsmParams | None = None, on_done: Callable[[int], None] | None = None,
                 chunk: int | None = None) -> SafetySweep:  # fmt: skip
    """Run N scenarios of K people each over the plans (scenario i: ``plans[i % len]``).

    Args:
        cell: The cell.
        plans: Plans of the orders swept (at least one).
        n: Number of scenarios (≥ 1).
        k: People per scenario (≥ 0).
        seed: Root seed (≥ 0): scenario i uses ``SeedSequence(seed).spawn(n)[i]``.
        runner: Where to run (default serially); results are identical on any runner.
        model: People distributions.
        params: SSM parameters (default: the cell's).
        on_done: Called with the number of scenarios just finished (a progress bar).
        chunk: Scenarios per task (default :func:`chunk_size` for the runner's workers); the
            results do not depend on it.

    Raises:
        InputError: For n ≤ 0, k < 0, seed < 0 or no plans.
        Interrupted: On Ctrl-C, carrying a :class:`SafetySweep` of what finished.
    """
    if k < 0:
        raise InputError.invalid("people", k, "an integer ≥ 0")
    if not plans:
        raise InputError.invalid("orders", [], "at least one order")
    seeds = scenario_seeds(seed, n)
    m = model if model is not None else PeopleModel()
    p = params if params is not None else cell.ssm
    parts = chunks(n, chunk or chunk_size(n, runner.workers if runner is not None else 1))
    tasks = [SafetyTask(cell, tuple(plans), k, tuple(r), tuple(seeds[i] for i in r), m, p)
             for r in parts]  # fmt: skip

    def counted(it: Iterator[tuple[int, Any]]) -> Iterator[tuple[int, Any]]:
        try:
            for i, part in it:  # the progress counts the scenarios of each finished task
                yield i, part
                if on_done is not None:
                    on_done(len(parts[i]))
        finally:  # a Ctrl-C in on_done: run_tasks (a generator) cancels what has not started
            close = getattr(it, "close", None)
            if close is not None:
                close()

    def flat(out: list[Any]) -> tuple[ScenarioResult | None, ...]:
        res: list[ScenarioResult | None] = [None] * n
        for rng_, part in zip(parts, out, strict=True):
            if part is not None:
                for i, r in zip(rng_, part, strict=True):
                    res[i] = r
        return tuple(res)

    try:
        out = collect(counted(run_tasks(safety_chunk, tasks, runner)), len(tasks))
    except Interrupted as exc:
        raise Interrupted(exc.partial, SafetySweep(tuple(plans), flat(exc.partial), seed, k)
                          ) from None  # fmt: skip
    return SafetySweep(tuple(plans), flat(out), seed, k)
