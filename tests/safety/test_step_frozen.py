"""``SsmMonitor.step`` against a frozen copy of itself at d85c521 (before issue 25 trimmed its
per-tick Python): the very same ticks, events, errors and state, bit for bit, over seeded
walkers, every form of the people arguments, stop reasons and the wait bound."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from numpy.typing import ArrayLike

from conebot.config import load_cell
from conebot.errors import InfeasibleError, InputError
from conebot.planning.planner import plan_order
from conebot.safety import tick as tick_module
from conebot.safety.safe_plan import SsmEvent
from conebot.safety.ssm import STALE, SsmMonitor, SsmTick
from conebot.safety.tick import BLOCKED, KINDS, MODE, STOPPED
from conebot.trajectory.plan import Plan

# Frozen oracle: src/conebot/safety/ssm.py at d85c521, verbatim but for names: SsmMonitor.step
# and _tick_record, with people_arrays from src/conebot/safety/tick.py at the same commit.


def _frozen_people_arrays(
    centers: ArrayLike, radii: ArrayLike, speeds: ArrayLike, where: str
) -> tuple[Any, Any, Any]:
    from conebot.model._jit import c_array

    try:
        c = c_array(np.asarray(centers, dtype=np.float64))
        r = c_array(np.asarray(radii, dtype=np.float64))
        v = c_array(np.asarray(speeds, dtype=np.float64))
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: people must be numeric ({exc})") from None
    if c.size == 0:
        c = np.zeros((0, 3))
    if c.ndim != 2 or c.shape[1] != 3:
        raise InputError.invalid("centers", c.shape, "shape (K, 3)", where)
    v = np.zeros(len(c)) if v.size == 0 else v
    if r.shape != (len(c),) or v.shape != (len(c),):
        raise InputError.invalid(
            "radii, speeds",
            (r.shape, v.shape),
            f"shape ({len(c)},) each (one per centre; speeds may be empty)",
            where,
        )
    return c, r, v


def _frozen_step(
    self: SsmMonitor,
    t: float,
    centers: ArrayLike = (),
    radii: ArrayLike = (),
    speeds: Sequence[float] = (),
    names: Sequence[str] = (),
    *,
    stop: str = "",
) -> SsmTick:
    c, r, v = _frozen_people_arrays(centers, radii, speeds, "SsmMonitor.step")
    who = [str(n) for n in names]
    if who and len(who) != len(c):
        raise InputError.invalid(
            "names", len(who), f"{len(c)} (one per centre) or none", "SsmMonitor.step"
        )
    status = tick_module._tick(
        *self._args, self._state, float(t), c, r, v, 1 if stop else 0, self._out
    )
    j = int(self._out[4])
    name = stop or ((who[j] if who else f"person{j + 1}") if j >= 0 else "")
    return _frozen_tick_record(self, float(t), self._out, name, status)


def _frozen_tick_record(self: SsmMonitor, t: float, row: Any, name: str, status: int) -> SsmTick:
    sigma, rate, d, sp = float(row[0]), float(row[1]), float(row[2]), float(row[3])
    if status == BLOCKED:
        since = self.stopped_since if self._state[MODE] == STOPPED else t
        raise InfeasibleError(
            f"blocked by {self.blocker or 'a person'} since {since:.3f} s: the monitored "
            f"cycle is {t - self.plan.cycle_time_s:.1f} s late, over ssm.max_wait_s = "
            f"{self.params.max_wait_s:g} s",
            SsmTick(t, sigma, rate, d, sp, name, sigma, rate, None),
        )
    event = None
    if row[7]:
        event = SsmEvent(KINDS[int(row[7])], t, sigma, d, sp, name)  # type: ignore[arg-type]
        self.events.append(event)
        self.blocker = name or self.blocker
    return SsmTick(t, sigma, rate, d, sp, name, float(row[5]), float(row[6]), event)


# ---- the comparison ----


def _plan() -> tuple[Plan, Any]:
    cell = load_cell("compact")
    return plan_order(["vanilla"], cell), cell


def _outcome(f: Any, *args: Any, **kw: Any) -> str:
    """repr of what a step returned or raised (repr: floats to the last bit, NaN == NaN)."""
    try:
        return repr(f(*args, **kw))
    except (InputError, InfeasibleError) as exc:
        return f"{type(exc).__name__}: {exc} | {getattr(exc, 'report', None)!r}"


def _people(rng: np.random.Generator, t: float, k: int) -> tuple[Any, ...]:
    """k walkers crossing the cell, seeded: their centres at t, radii, speeds and names."""
    y = rng.uniform(-1.5, 1.5, k)
    x = -3.0 + 0.9 * t + rng.uniform(-0.2, 0.2, k)
    return (
        np.column_stack([x, y, np.full(k, 0.8)]),
        np.full(k, 0.25),
        list(rng.uniform(0, 2, k)),
        [f"walker{i}" for i in range(k)],
    )


FORMS = ("arrays", "lists", "tuples", "no names", "no speeds", "generator names", "numpy names")


def _form(form: str, c: Any, r: Any, v: Any, names: Any) -> tuple[Any, ...]:
    if form == "lists":
        return c.tolist(), r.tolist(), list(v), names
    if form == "tuples":
        return tuple(map(tuple, c)), tuple(r), tuple(v), tuple(names)
    if form == "no names":
        return c, r, v, ()
    if form == "no speeds":
        return c, r, (), names
    if form == "generator names":
        return c, r, np.array(v), (n for n in names)
    if form == "numpy names":
        return c, r, np.array(v), np.array(names)
    return c, r, np.array(v), names


@pytest.mark.parametrize("form", FORMS)
def test_the_step_gives_the_frozen_step_s_ticks(form: str) -> None:
    plan, cell = _plan()
    new, old = SsmMonitor(plan, cell), SsmMonitor(plan, cell)
    rng = np.random.default_rng(FORMS.index(form))
    t, n, kinds = 0.0, 0, set()
    ticks = 4000 if form == "arrays" else 600  # the whole cycle once; the forms' conversions
    while not new.done and n < ticks:
        c, r, v, names = _people(rng, t, int(rng.integers(0, 6)))
        stop = STALE if n % 97 == 50 else ""
        args = _form(form, c, r, v, names)
        b = _outcome(_frozen_step, old, t, *_form(form, c, r, v, names), stop=stop)
        a = _outcome(new.step, t, *args, stop=stop)
        assert a == b, f"tick {n} at t = {t}"
        assert new._state.tobytes() == old._state.tobytes()
        assert repr(new.events) == repr(old.events) and new.blocker == old.blocker
        kinds |= {e.kind for e in new.events}
        t, n = t + cell.ssm.tick_s, n + 1
    if form == "arrays":
        assert new.done and kinds == {"slowdown", "stop", "resume", "full-speed"}
    else:
        assert n == ticks and {"slowdown", "full-speed"} <= kinds


def test_errors_and_the_wait_bound_are_the_frozen_step_s() -> None:
    plan, cell = _plan()
    new, old = SsmMonitor(plan, cell), SsmMonitor(plan, cell)
    bad = [
        ((np.zeros((2, 2)), [0.2, 0.2]), {}),
        ((np.zeros((2, 3)), [0.2]), {}),
        ((np.zeros((2, 3)), [0.2, 0.2], [1.0]), {}),
        ((["a", "b", "c"], [0.2]), {}),
        ((np.zeros((2, 3)), [0.2, 0.2], [], ["one"]), {}),
        (([[0, 0, 0]], [None]), {}),
        (([[0, 0, 0]], [0.2], [1j]), {}),
        (([[0, 0, 0]], [[0.2]]), {}),
    ]
    for args, kw in bad:
        assert _outcome(new.step, 0.0, *args, **kw) == _outcome(_frozen_step, old, 0.0, *args)
    blocker = (np.array([[0.3, 0.0, 0.5]]), [0.3], [0.0], ["Ann"])  # on the arm: a stop
    t = 0.0
    while True:
        a = _outcome(new.step, t, *blocker)
        assert a == _outcome(_frozen_step, old, t, *blocker)
        if a.startswith("InfeasibleError"):
            break
        t += 0.05
    assert "blocked by Ann" in a and t > cell.ssm.max_wait_s and math.isfinite(t)
