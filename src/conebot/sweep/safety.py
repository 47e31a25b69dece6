"""Monte-Carlo safety sweep: thousands of seeded people scenarios through the SSM monitor.

Scenario i draws K people (:mod:`conebot.sweep.crowd`) from ``SeedSequence(seed).spawn(N)[i]``,
gives the monitor their *measured* tracks and checks the result against the *true* people
(:mod:`conebot.sweep.scenario`: the margin, violations, contacts while moving, the delay, the
stops, blocked cycles); this module runs many of them on a runner and sums them up. Where the
cell states a sensing range, the monitor sees people only within it. What is checked and why:
docs/collision.md, "The safety sweep".
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from conebot.errors import InputError
from conebot.model.cell import Cell, SsmParams
from conebot.sweep.crowd import PeopleModel
from conebot.sweep.execution import (
    Interrupted,
    Runner,
    chunks,
    collect,
    run_tasks,
    scenario_seeds,
)
from conebot.sweep.scenario import ScenarioResult, run_scenario
from conebot.trajectory.plan import Plan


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
    return [
        run_scenario(task.cell, task.plans[i % n], s, task.k, i, task.model, task.params)[0]
        for i, s in zip(task.indices, task.seeds, strict=True)
    ]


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
        "delay_s": {
            "mean": float(delay.mean()),
            "max": float(delay.max()),
            **{f"p{p}": float(np.percentile(delay, p)) for p in pct},
        },
        "stops_per_cycle": {
            "mean": float(stops.mean()),
            "max": int(stops.max()),
            "p50": float(np.percentile(stops, 50)),
            "cycles_with_a_stop": float(np.mean(stops > 0)),
        },
        "stopped_s_per_cycle": float(np.mean([r.stopped_s for r in results])),
        "min_margin_m": float(finite.min()) if finite.size else None,
        "margin_m_p1": float(np.percentile(finite, 1)) if finite.size else None,
        "min_separation_m": float(min(r.min_separation_m for r in results)),
        "contacts_moving": int(sum(r.contacts_moving for r in results)),
        "scenarios_touching_a_standing_arm": int(sum(r.contacts_standing > 0 for r in results)),
        "orders_per_hour_without_people": 3600.0 * len(results) / planned,
        "orders_per_hour_with_people": 3600.0 * len(results) / real,
    }


def plan_task(task: tuple[Cell, tuple[str, ...]]) -> Plan:
    """Plan one order (module level, so executors can send it)."""
    from conebot.planning.planner import plan_order

    cell, order = task
    return plan_order(order, cell)


def plan_orders(
    cell: Cell,
    orders: list[tuple[str, ...]],
    runner: Runner | None = None,
    on_done: Callable[[int], None] | None = None,
) -> list[Plan]:
    """Plan (and verify) every order, on the runner; in the orders' order."""
    out: list[Plan] = collect(
        run_tasks(plan_task, [(cell, o) for o in orders], runner), len(orders), on_done
    )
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


def safety_sweep(
    cell: Cell,
    plans: list[Plan],
    n: int,
    k: int,
    seed: int = 0,
    runner: Runner | None = None,
    model: PeopleModel | None = None,
    params: SsmParams | None = None,
    on_done: Callable[[int], None] | None = None,
    chunk: int | None = None,
) -> SafetySweep:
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
    tasks = [
        SafetyTask(cell, tuple(plans), k, tuple(r), tuple(seeds[i] for i in r), m, p) for r in parts
    ]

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
        raise Interrupted(
            exc.partial, SafetySweep(tuple(plans), flat(exc.partial), seed, k)
        ) from None
    return SafetySweep(tuple(plans), flat(out), seed, k)
