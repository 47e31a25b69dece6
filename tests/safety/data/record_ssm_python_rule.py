"""Records ssm_python_rule.json: the Python tick rule's timelines, with the inputs they came from.

Run it against conebot at the last commit with the Python tick rule (a2e7ddb^, before the
compiled kernel), from this repository's root::

    git archive a2e7ddb^ src | tar -x -C /tmp/python-rule
    PYTHONPATH=/tmp/python-rule/src python tests/safety/data/record_ssm_python_rule.py

Each case stores the plan (every segment and its law's pieces) and the measured tracks the
rule was run on, not only the seeds and the order: the planner's output is not a well-
conditioned function of its last bits (the cone law's shooting bisects a switch time), so a
plan rebuilt on another machine can differ by ~1e-7 s or more, and the timeline with it. With
the inputs frozen the test compares the tick rule alone (see tests/safety/test_tick.py).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

CASES = (
    ("compact", ("vanilla",), 0, 4, 60.0),
    ("compact", ("vanilla",), 1, 4, 60.0),
    ("default", ("vanilla", "mango"), 2, 4, 60.0),
    ("counter", ("chocolate",), 3, 6, 60.0),
    ("compact", ("mango", "vanilla", "chocolate"), 4, 10, 2.0),
)
"""(cell, order, scenario seed, people, max_wait_s): three cells, one case blocked (the last)."""
SAMPLE_EVERY = 101
"""Every 101st tick of the float columns is kept (the events all)."""


def _floats(x: Any) -> list[float]:
    return [float(v) for v in np.asarray(x, dtype=np.float64).ravel()]


def plan_document(plan: Any) -> dict[str, Any]:
    """A Plan as JSON (floats by repr: the same bits back); no verification report."""

    def move(m: Any) -> dict[str, Any] | None:
        if m is None:
            return None
        pr = m.profile
        profile = {k: _floats(getattr(pr, k)) for k in ("t", "p", "v", "a", "j")}
        return {
            "q_from": _floats(m.q_from),
            "q_to": _floats(m.q_to),
            "law": m.law,
            "time_scale": float(m.time_scale),
            "profile": profile,
        }

    return {
        "order": list(plan.order),
        "cell_name": plan.cell_name,
        "law": plan.law,
        "cycle_time_s": float(plan.cycle_time_s),
        "cone_slowdown_s": float(plan.cone_slowdown_s),
        "branches": list(plan.branches),
        "arrivals": [[name, _floats(q)] for name, q in plan.arrivals],
        "segments": [
            {
                "kind": s.kind,
                "start_s": float(s.start_s),
                "duration_s": float(s.duration_s),
                "origin": s.origin,
                "target": s.target,
                "label": s.label,
                "q_from": _floats(s.q_from),
                "q_to": _floats(s.q_to),
                "move": move(s.move),
            }
            for s in plan.segments
        ],
    }


def record() -> dict[str, Any]:
    """Run every case through the installed conebot's monitor_plan: {"plans": {key: plan},
    "cases": [case]}, each case naming its plan by key (two cases share one)."""
    from conebot.config import load_cell
    from conebot.errors import InfeasibleError
    from conebot.planning import plan_order
    from conebot.safety.ssm import monitor_plan
    from conebot.sweep.crowd import PeopleModel, draw_people
    from conebot.sweep.execution import scenario_seeds
    from conebot.sweep.scenario import scenario_entry_radius

    plans: dict[str, Any] = {}
    cases = []
    for name, order, seed, k, max_wait in CASES:
        cell = load_cell(name)
        plan = plan_order(list(order), cell)
        rng = np.random.default_rng(scenario_seeds(seed, 1)[0])
        m = PeopleModel()
        ring = scenario_entry_radius(cell, plan, cell.ssm, m)
        people = [p.measured for p in draw_people(rng, cell, plan.cycle_time_s, k, m, ring)]
        params = dataclasses.replace(cell.ssm, max_wait_s=max_wait)
        blocked = ""
        try:
            safe = monitor_plan(plan, cell, people, params)
        except InfeasibleError as exc:
            safe, blocked = exc.report, str(exc)
        every = slice(None, None, SAMPLE_EVERY)
        key = f"{name}: {', '.join(order)}"
        doc = plans.setdefault(key, plan_document(plan))
        assert doc == plan_document(plan), key  # one order plans the same in one process
        case: dict[str, Any] = {
            "cell": name,
            "order": list(order),
            "seed": seed,
            "people": k,
            "max_wait_s": max_wait,
            "plan": key,
            "tracks": [
                {
                    "name": p.name,
                    "radius": float(p.radius),
                    "times": _floats(p.times),
                    "points": _floats(p.points),
                }
                for p in people
            ],
            "ticks": len(safe.t),
            "blocked": blocked,
            "sample_every": SAMPLE_EVERY,
        }
        for f in ("t", "sigma", "rate", "separation_m", "protective_m"):
            case[f] = _floats(getattr(safe, f)[every])
        case["events"] = [
            [
                e.kind,
                float(e.t_s),
                float(e.plan_time_s),
                float(e.separation_m),
                float(e.protective_distance_m),
                e.obstacle,
            ]
            for e in safe.events
        ]
        cases.append(case)
    return {"plans": plans, "cases": cases}


if __name__ == "__main__":
    import conebot.safety.ssm as ssm

    if hasattr(ssm, "_run") or not hasattr(ssm.SsmMonitor, "step"):
        sys.exit("record with conebot at a2e7ddb^ (the Python tick rule) on PYTHONPATH")
    path = Path(__file__).with_name("ssm_python_rule.json")
    path.write_text(json.dumps(record(), separators=(",", ":")) + "\n", "utf-8")
    print(f"wrote {path}")
