"""Sweeps at scale: Monte-Carlo safety certification and cell-layout search.

* :mod:`~conebot.sweep.execution` — one execution layer: serial, a local process pool or a
  Dask cluster (any :class:`concurrent.futures.Executor`), seeds from ``SeedSequence.spawn``;
* :mod:`~conebot.sweep.crowd` — the people of a scenario and what the sensor sees;
* :mod:`~conebot.sweep.safety` — the safety sweep and its independent checks;
* :mod:`~conebot.sweep.layout` — the layout search (scipy's differential evolution);
* :mod:`~conebot.sweep.layout_space` — what it varies, within which bounds; a point as a cell;
* :mod:`~conebot.sweep.output` — CSV/JSON/track files and the text summary;
* :mod:`~conebot.sweep.plots` — the pictures (matplotlib, into the caller's axes).
"""

from conebot.sweep.crowd import PeopleModel, Person, draw_people
from conebot.sweep.execution import (
    ClusterError,
    Interrupted,
    Runner,
    dask_executor,
    process_runner,
    run_tasks,
    scenario_seeds,
    serial_runner,
)
from conebot.sweep.safety import SafetySweep, safety_sweep
from conebot.sweep.scenario import ScenarioResult, run_scenario

__all__ = [
    "ClusterError",
    "Interrupted",
    "PeopleModel",
    "Person",
    "Runner",
    "SafetySweep",
    "ScenarioResult",
    "dask_executor",
    "draw_people",
    "process_runner",
    "run_scenario",
    "run_tasks",
    "safety_sweep",
    "scenario_seeds",
    "serial_runner",
]
