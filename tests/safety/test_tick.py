"""The compiled SSM tick: the same timeline as the Python rule it replaced, bit for bit."""

from __future__ import annotations

import dataclasses
import importlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.errors import InfeasibleError
from conebot.model._jit import _bind_callees
from conebot.planning import plan_order
from conebot.safety.protective import protective_distance, protective_distances
from conebot.safety.ssm import SsmMonitor, monitor_plan
from conebot.safety.tick import _position, _run, plan_arrays
from conebot.sweep.execution import scenario_seeds
from conebot.sweep.people import PeopleModel, draw_people
from conebot.sweep.safety import scenario_entry_radius

FROZEN = json.loads((Path(__file__).parent / "data" / "ssm_python_rule.json").read_text())
"""monitor_plan's timelines from the Python tick rule (conebot before the compiled kernel):
every 101st tick, all events, on five seeded scenarios of three cells (one blocked)."""


@pytest.mark.parametrize("case", FROZEN, ids=lambda c: f"{c['cell']}-{c['seed']}")
def test_the_compiled_rule_gives_the_python_rule_s_timeline(case: dict) -> None:  # type: ignore[type-arg]
    cell = load_cell(case["cell"])
    plan = plan_order(case["order"], cell)
    rng = np.random.default_rng(scenario_seeds(case["seed"], 1)[0])
    m = PeopleModel()
    ring = scenario_entry_radius(cell, plan, cell.ssm, m)
    people = draw_people(rng, cell, plan.cycle_time_s, case["people"], m, ring)
    params = dataclasses.replace(cell.ssm, max_wait_s=case["max_wait_s"])
    blocked = ""
    try:
        safe = monitor_plan(plan, cell, [p.measured for p in people], params)
    except InfeasibleError as exc:
        safe, blocked = exc.report, str(exc)
    assert blocked == case["blocked"] and len(safe.t) == case["ticks"]
    every = slice(None, None, case["sample_every"])
    for f in ("t", "sigma", "rate", "separation_m", "protective_m"):
        np.testing.assert_array_equal(getattr(safe, f)[every], np.array(case[f]), err_msg=f)
    got = [[e.kind, e.t_s, e.plan_time_s, e.separation_m, e.protective_distance_m, e.obstacle]
           for e in safe.events]  # fmt: skip
    assert got == case["events"]


def test_the_position_kernel_is_profile_position_at() -> None:
    cell = load_cell("compact")  # shaped (many-piece) laws and jerk-limited ones
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    a = plan_arrays(plan, np.zeros(len(plan.segments)), np.zeros(len(plan.segments)))
    rng = np.random.default_rng(5)
    n = 0
    for k, seg in enumerate(plan.segments):
        if seg.move is None:
            continue
        pr = seg.move.profile
        lo, hi = int(a.offsets[k]), int(a.offsets[k + 1])
        assert hi - lo == len(pr.t)
        for t in [-0.1, 0.0, *pr.t, *rng.uniform(0, pr.duration, 50), pr.duration + 1]:
            assert _position(a.pieces, lo, hi, float(t)) == pr.position_at(float(t))
            n += 1
    assert n > 500


def test_the_loop_and_the_live_step_run_one_rule() -> None:
    """_run's ticks equal SsmMonitor.step fed the same people tick by tick (both call _tick)."""
    cell = load_cell("compact")
    plan = plan_order(["mango"], cell)
    rng = np.random.default_rng(scenario_seeds(11, 1)[0])
    m = PeopleModel()
    ring = scenario_entry_radius(cell, plan, cell.ssm, m)
    people = [p.measured for p in draw_people(rng, cell, plan.cycle_time_s, 5, m, ring)]
    safe = monitor_plan(plan, cell, people)
    mon = SsmMonitor(plan, cell)
    sep = []
    for t in safe.t:
        on = [p for p in people if p.active(t)]
        tick = mon.step(float(t), [p.position(t) for p in on], [p.radius for p in on],
                        [p.max_speed for p in on], [p.name for p in on])  # fmt: skip
        sep.append(tick.separation_m)
    np.testing.assert_array_equal(sep, safe.separation_m)
    assert tuple(mon.events) == safe.events and mon.done and len(safe.events) >= 2


def test_protective_distances_is_the_scalar_formula_elementwise() -> None:
    p = load_cell("compact").ssm
    rng = np.random.default_rng(2)
    d, r, v, b, s = rng.uniform(0, 2, (5, 200))
    b[::7] = np.inf
    got = protective_distances(p, d, r, v, b, s)
    want = [protective_distance(p, *x) for x in zip(d, r, v, b, s, strict=True)]
    np.testing.assert_array_equal(got, want)
    # by hand: far (v_h 1.6), rate 0.5, v_bound 1.2, β 3 → 1.6·(0.1 + 1/6) + 0.06 + 0.05 + 0.07
    assert protective_distances(p, [1.0], 0.5, 1.2, 3.0)[0] == pytest.approx(0.6066666666666667)


def test_a_kernel_calling_kernels_is_cached_under_its_callees_source(tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch
                                                                     ) -> None:  # fmt: skip
    """numba checks only the caller's file: the caller's cached name carries its callees'."""
    (tmp_path / "kb.py").write_text("from conebot.model._jit import kernel\n\n"
                                    "@kernel\ndef g(x):\n    return x + 1.0\n")  # fmt: skip
    (tmp_path / "ka.py").write_text("from conebot.model._jit import kernel\nfrom kb import g\n\n"
                                    "@kernel\ndef f(x):\n    return 2.0 * g(x)\n")  # fmt: skip
    monkeypatch.syspath_prepend(str(tmp_path))
    names = []
    for body in ("x + 1.0", "x + 2.0"):
        (tmp_path / "kb.py").write_text("from conebot.model._jit import kernel\n\n"
                                        f"@kernel\ndef g(x):\n    return {body}\n")  # fmt: skip
        for mod in ("ka", "kb"):
            sys.modules.pop(mod, None)
        ka = importlib.import_module("ka")
        bound = _bind_callees(ka.f.__wrapped__)
        assert bound.__globals__["g"] is ka.g.dispatcher()  # the callee's compiled form
        names.append(bound.__qualname__)
    assert names[0].startswith("f_") and names[0] != names[1]
    assert _bind_callees(ka.g.__wrapped__) is ka.g.__wrapped__  # no callees: itself
    # a file reached only through a callee in an already-seen file counts too: f (ka) → g (kb)
    # → g2 (kb) → h (kc); and a kernel calling itself is not bound to itself
    kb_src = ("from conebot.model._jit import kernel\nfrom kc import h\n\n"
              "@kernel\ndef g2(x):\n    return h(x)\n\n"
              "@kernel\ndef g(x):\n    return g2(x) if x > 0 else g(1.0)\n")
    (tmp_path / "kb.py").write_text(kb_src)
    chain = []
    for body in ("x + 1.0", "x + 3.0"):
        (tmp_path / "kc.py").write_text("from conebot.model._jit import kernel\n\n"
                                        f"@kernel\ndef h(x):\n    return {body}\n")  # fmt: skip
        for mod in ("ka", "kb", "kc"):
            sys.modules.pop(mod, None)
        ka = importlib.import_module("ka")
        chain.append(_bind_callees(ka.f.__wrapped__).__qualname__)
    assert chain[0] != chain[1]
    kb = sys.modules["kb"]
    assert _bind_callees(kb.g.__wrapped__).__globals__["g"] is kb.g  # not bound: no recursion


def test_the_loop_compiles_once() -> None:
    cell = load_cell("compact")
    plan = plan_order(["vanilla"], cell)
    people = draw_people(np.random.default_rng(1), cell, plan.cycle_time_s, 3, PeopleModel(), 3.0)
    for group in ([], [p.measured for p in people]):
        monitor_plan(plan, cell, group)
    assert len(_run.dispatcher().signatures) == 1  # type: ignore[attr-defined]


def test_a_tick_with_mismatched_people_arrays_is_refused() -> None:
    """The kernel trusts its lengths, so step checks them (a short radii would be read past)."""
    from conebot.errors import InputError

    cell = load_cell("compact")
    mon = SsmMonitor(plan_order(["vanilla"], cell), cell)
    for args in ((np.zeros((2, 3)), [0.2], [1.0, 1.0]), (np.zeros((2, 3)), [0.2, 0.2], [1.0]),
                 ((), [0.2]), ((), (), [1.0])):  # fmt: skip
        with pytest.raises(InputError, match=r"SsmMonitor.step.radii, speeds = .* is invalid"):
            mon.step(0.0, *args)
    with pytest.raises(InputError, match=r"centers = \(2, 2\) is invalid; allowed: shape \(K, 3\)"):
        mon.step(0.0, np.zeros((2, 2)), [0.2, 0.2])
    with pytest.raises(InputError, match=r"names = 1 is invalid; allowed: 2 \(one per centre\)"):
        mon.step(0.0, np.zeros((2, 3)) + 0.1, [0.2, 0.2], [], ["a"])  # before the tick ran
    assert mon.sigma == 0.0 and mon.rate == 0.0 and not mon.events
    assert mon.step(0.0, np.zeros((2, 3)) + 3.0, [0.2, 0.2]).binding == "person1"


def test_separations_refuse_what_the_kernel_would_read_past() -> None:
    from conebot.errors import InputError
    from conebot.safety.ssm import separations

    cell = load_cell("compact")
    for q, c, r, what in ((np.zeros(2), np.zeros((1, 3)), [0.1], "q must have shape"),
                          (np.zeros((1, 4)), np.zeros((1, 3)), [0.1], "shape \\(4,\\)"),
                          (np.zeros(4), np.zeros((2, 2)), [0.1, 0.1], "centers"),
                          (np.zeros(4), [[0.0, 0.0, 1.0]], [0.1, 0.2], "radii")):  # fmt: skip
        with pytest.raises(InputError, match=what):
            separations(cell, q, c, r)  # type: ignore[arg-type]
    d = separations(cell, np.zeros(4), [[3.0, 0.0, 0.0]], [0.2])  # type: ignore[arg-type]
    assert d.shape == (1,) and d[0] > 2.0


def test_a_plan_the_kernel_cannot_read_is_refused() -> None:
    from conebot.errors import InputError
    from conebot.trajectory.profile import Profile

    cell = load_cell("compact")
    plan = plan_order(["vanilla"], cell)
    n = len(plan.segments)
    with pytest.raises(InputError, match="segments = \\(\\) is invalid; allowed: at least one"):
        plan_arrays(dataclasses.replace(plan, segments=()), np.zeros(0), np.zeros(0))
    k = next(i for i, g in enumerate(plan.segments) if g.move is not None)
    bad = dataclasses.replace(plan.segments[k].move, profile=Profile((0.0,), (0.0,), (0.0,),
                                                                      (0.0,), ()))  # fmt: skip
    segs = list(plan.segments)
    segs[k] = dataclasses.replace(segs[k], move=bad)
    with pytest.raises(InputError, match=f"segment {k}.profile = '1 breakpoints, 0 jerks' is"):
        plan_arrays(dataclasses.replace(plan, segments=tuple(segs)), np.zeros(n), np.zeros(n))
