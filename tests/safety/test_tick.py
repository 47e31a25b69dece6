"""The compiled SSM tick: the Python rule's timelines (frozen, to a stated tolerance), and the
same bits as its own Python source run in this process."""

from __future__ import annotations

import dataclasses
import functools
import importlib
import json
import sys
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.errors import InfeasibleError
from conebot.model._jit import _bind_callees, _callees
from conebot.model.shapes import MovingSphere
from conebot.planning import plan_order
from conebot.planning.protective import protective_distance, protective_distances
from conebot.safety import ssm
from conebot.safety.safe_plan import SafePlan
from conebot.safety.ssm import SsmMonitor, monitor_plan
from conebot.safety.tick import _position, _run, plan_arrays
from conebot.sweep.crowd import PeopleModel, draw_people
from conebot.sweep.execution import scenario_seeds
from conebot.sweep.scenario import scenario_entry_radius
from conebot.trajectory.move import Move
from conebot.trajectory.plan import Plan, Segment
from conebot.trajectory.profile import Profile
from tests.helpers import JIT

FROZEN = json.loads((Path(__file__).parent / "data" / "ssm_python_rule.json").read_text())
"""monitor_plan's timelines from the Python tick rule (conebot before the compiled kernel, at
a2e7ddb^; data/record_ssm_python_rule.py), with the plans and measured tracks they ran on:
every 101st tick, all events, on five scenarios of three cells (one blocked)."""
CASES = FROZEN["cases"]

ATOL = 1e-9
"""Tolerance for the frozen timelines' floats (σ, t [s]; rate; separation, S_p [m]).

The file was recorded on another machine, so its floats are compared to a tolerance and its
discrete outcomes (blocked or not and why, tick count, event kinds, order and people)
exactly. The inputs are frozen too (the plan and the tracks), so what differs between machines
is the tick's own arithmetic: libm's sin/cos in the separation kernel (≤ 1 ulp, by libm
version), a BLAS dot in the arm's speed bound, numba's and numpy's code paths for the CPU.
Each tick's separation, S_p and rate (values ≤ ~10) then differ by a few ulp, ~1e-15; σ adds
rate·dt once a tick, each addition rounding by ≤ ulp(60 s)/2 ≈ 3.6e-15, so over the longest
case's 11,672 ticks σ drifts by ≲ 1e4 × 4e-15 ≈ 5e-11. Measured: every track point moved by
4e-16 (relative) moves every timeline here by ≤ 2e-14 and changes no event. 1e-9 is 20×
that bound and 1000× below a 1e-6 change, which fails.

(The plans are frozen because the planner is not that well conditioned: a2 of the compact cell
one ulp larger moves its three-flavor plan's "to mango" by 6.6e-8 s and this timeline by
~1e-7, two ulp larger by 3.55 ms — the cone law's shooting, a bisection on a switch time with
4 ms pieces, loses one piece. Rebuilt from seeds on another machine, the old sample was off by
up to 2.3e-7.)"""


def _array(x: list[float], *shape: int) -> np.ndarray:
    a = np.array(x, dtype=np.float64).reshape(*shape)
    a.flags.writeable = False
    return a


def _frozen_plan(doc: dict[str, Any]) -> Plan:
    """The recorded plan (every float as recorded; no verification report)."""

    def move(m: dict[str, Any] | None) -> Move | None:
        if m is None:
            return None
        pr = Profile(*(tuple(m["profile"][k]) for k in ("t", "p", "v", "a", "j")))
        return Move(_array(m["q_from"], 4), _array(m["q_to"], 4), pr, m["law"], m["time_scale"])

    segments = tuple(
        Segment(
            s["kind"],
            s["start_s"],
            s["duration_s"],
            s["origin"],
            s["target"],
            s["label"],
            _array(s["q_from"], 4),
            _array(s["q_to"], 4),
            move(s["move"]),
        )
        for s in doc["segments"]
    )
    return Plan(
        tuple(doc["order"]),
        doc["cell_name"],
        doc["law"],
        segments,
        tuple((n, _array(q, 4)) for n, q in doc["arrivals"]),
        doc["cycle_time_s"],
        doc["cone_slowdown_s"],
        tuple(doc["branches"]),
    )


def _frozen_run(case: dict[str, Any]) -> tuple[SafePlan, str]:
    """monitor_plan on a case's recorded plan and tracks: (the timeline, the block message)."""
    cell = load_cell(case["cell"])
    plan = _frozen_plan(FROZEN["plans"][case["plan"]])
    people = [
        MovingSphere(p["name"], p["radius"], _array(p["times"], -1), _array(p["points"], -1, 3))
        for p in case["tracks"]
    ]
    params = dataclasses.replace(cell.ssm, max_wait_s=case["max_wait_s"])
    try:
        return monitor_plan(plan, cell, people, params), ""
    except InfeasibleError as exc:
        return exc.report, str(exc)


def _check_frozen(case: dict[str, Any], safe: SafePlan, blocked: str) -> None:
    assert blocked == case["blocked"] and len(safe.t) == case["ticks"]
    assert [(e.kind, e.obstacle) for e in safe.events] == [(e[0], e[5]) for e in case["events"]]
    every = slice(None, None, case["sample_every"])
    for f in ("t", "sigma", "rate", "separation_m", "protective_m"):
        np.testing.assert_allclose(getattr(safe, f)[every], case[f], rtol=0, atol=ATOL, err_msg=f)
    got = [[e.t_s, e.plan_time_s, e.separation_m, e.protective_distance_m] for e in safe.events]
    np.testing.assert_allclose(
        np.reshape(got, (-1, 4)),
        np.reshape([e[1:5] for e in case["events"]], (-1, 4)),
        rtol=0,
        atol=ATOL,
        err_msg="events",
    )


@functools.cache
def _frozen_timeline(i: int) -> tuple[SafePlan, str]:
    """``_frozen_run`` of case i, once a session."""
    return _frozen_run(CASES[i])


@pytest.mark.parametrize("i", range(len(CASES)), ids=[f"{c['cell']}-{c['seed']}" for c in CASES])
def test_the_compiled_rule_gives_the_python_rule_s_timeline(i: int) -> None:
    _check_frozen(CASES[i], *_frozen_timeline(i))


def test_the_frozen_comparison_fails_on_a_small_change() -> None:
    """A recorded σ, rate or event time off by 1e-6 fails (and a changed kind, as a sanity
    check that the comparison is not vacuous)."""
    case = CASES[4]  # blocked, ten people
    safe, blocked = _frozen_timeline(4)
    _check_frozen(case, safe, blocked)
    for f, i in (("sigma", 17), ("rate", 20), ("separation_m", 30)):
        bad = {**case, f: [*case[f][:i], case[f][i] + 1e-6, *case[f][i + 1 :]]}
        with pytest.raises(AssertionError, match=f):
            _check_frozen(bad, safe, blocked)
    moved = [list(e) for e in case["events"]]
    moved[1][1] += 1e-6
    with pytest.raises(AssertionError, match="events"):
        _check_frozen({**case, "events": moved}, safe, blocked)
    moved[1][1], moved[1][0] = case["events"][1][1], "resume"
    with pytest.raises(AssertionError):
        _check_frozen({**case, "events": moved}, safe, blocked)


def _python_twin(k: Any) -> Any:
    """The kernel ``k`` as plain Python: its source, with every kernel it calls (by module-level
    name) bound to that kernel's Python twin in turn."""
    fn = k.__wrapped__
    g = {**fn.__globals__, **{n: _python_twin(c) for n, c in _callees(fn).items()}}
    return types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)


@pytest.mark.skipif(not JIT, reason="NUMBA_DISABLE_JIT: both sides would be the Python source")
def test_the_compiled_loop_gives_its_python_source_s_bits(monkeypatch: pytest.MonkeyPatch) -> None:
    """Same process, same machine, the same IEEE operations in the same order (numba does not
    contract or reorder without fastmath, and calls the same libm): the very same bits."""
    compiled, why = _frozen_timeline(4)
    monkeypatch.setattr(ssm, "_run", _python_twin(_run))
    python, why_python = _frozen_run(CASES[4])
    assert why_python == why and python.events == compiled.events
    for f in ("t", "sigma", "rate", "separation_m", "protective_m"):
        np.testing.assert_array_equal(getattr(python, f), getattr(compiled, f), err_msg=f)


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
        tick = mon.step(
            float(t),
            [p.position(t) for p in on],
            [p.radius for p in on],
            [p.max_speed for p in on],
            [p.name for p in on],
        )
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


def test_a_kernel_calling_kernels_is_cached_under_its_callees_source(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """numba checks only the caller's file: the caller's cached name carries its callees'."""
    (tmp_path / "kb.py").write_text(
        "from conebot.model._jit import kernel\n\n@kernel\ndef g(x):\n    return x + 1.0\n"
    )
    (tmp_path / "ka.py").write_text(
        "from conebot.model._jit import kernel\nfrom kb import g\n\n"
        "@kernel\ndef f(x):\n    return 2.0 * g(x)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    names = []
    for body in ("x + 1.0", "x + 2.0"):
        (tmp_path / "kb.py").write_text(
            f"from conebot.model._jit import kernel\n\n@kernel\ndef g(x):\n    return {body}\n"
        )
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
    kb_src = (
        "from conebot.model._jit import kernel\nfrom kc import h\n\n"
        "@kernel\ndef g2(x):\n    return h(x)\n\n"
        "@kernel\ndef g(x):\n    return g2(x) if x > 0 else g(1.0)\n"
    )
    (tmp_path / "kb.py").write_text(kb_src)
    chain = []
    for body in ("x + 1.0", "x + 3.0"):
        (tmp_path / "kc.py").write_text(
            f"from conebot.model._jit import kernel\n\n@kernel\ndef h(x):\n    return {body}\n"
        )
        for mod in ("ka", "kb", "kc"):
            sys.modules.pop(mod, None)
        ka = importlib.import_module("ka")
        chain.append(_bind_callees(ka.f.__wrapped__).__qualname__)
    assert chain[0] != chain[1]
    kb = sys.modules["kb"]
    assert _bind_callees(kb.g.__wrapped__).__globals__["g"] is kb.g  # not bound: no recursion


@pytest.mark.skipif(not JIT, reason="NUMBA_DISABLE_JIT: nothing is compiled, no signatures")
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
    for args in (
        (np.zeros((2, 3)), [0.2], [1.0, 1.0]),
        (np.zeros((2, 3)), [0.2, 0.2], [1.0]),
        ((), [0.2]),
        ((), (), [1.0]),
    ):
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
    for q, c, r, what in (
        (np.zeros(2), np.zeros((1, 3)), [0.1], "q must have shape"),
        (np.zeros((1, 4)), np.zeros((1, 3)), [0.1], "shape \\(4,\\)"),
        (np.zeros(4), np.zeros((2, 2)), [0.1, 0.1], "centers"),
        (np.zeros(4), [[0.0, 0.0, 1.0]], [0.1, 0.2], "radii"),
    ):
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
    bad = dataclasses.replace(
        plan.segments[k].move, profile=Profile((0.0,), (0.0,), (0.0,), (0.0,), ())
    )
    segs = list(plan.segments)
    segs[k] = dataclasses.replace(segs[k], move=bad)
    with pytest.raises(InputError, match=f"segment {k}.profile = '1 breakpoints, 0 jerks' is"):
        plan_arrays(dataclasses.replace(plan, segments=tuple(segs)), np.zeros(n), np.zeros(n))
