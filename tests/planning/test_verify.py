"""The verifier trusts nothing of the plan: the tamper suite.

Every tampered plan is built through the public types (``dataclasses.replace`` on
:class:`Plan`, :class:`Segment`, :class:`Move` and :class:`Profile`) and must be rejected with
a message that names what is wrong. The untampered plan passes.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable

import numpy as np
import pytest

from conebot import InfeasibleError
from conebot.model.cell import Cell
from conebot.planning.planner import plan_order
from conebot.planning.verify import verify_plan
from conebot.trajectory.plan import Plan, Segment

ORDER = ["vanilla", "chocolate", "mango"]


@pytest.fixture(scope="module")
def good(cell: Cell) -> Plan:
    return plan_order(ORDER, cell)


def _segments(plan: Plan, segs: list[Segment]) -> Plan:
    """The plan with these segments, laid back to back from t = 0 (so only what was meant to
    change changes: the timeline stays well-formed)."""
    t, out = 0.0, []
    for s in segs:
        out.append(dataclasses.replace(s, start_s=t))
        t += s.duration_s
    return dataclasses.replace(plan, segments=tuple(out), cycle_time_s=t)


def _moves(plan: Plan) -> list[int]:
    return [i for i, s in enumerate(plan.segments) if s.kind == "move"]


def _dwells_scaled(f: float) -> Callable[[Plan, Cell], tuple[Plan, Cell]]:
    def tamper(p: Plan, c: Cell) -> tuple[Plan, Cell]:
        segs = [
            dataclasses.replace(s, duration_s=s.duration_s * f) if s.kind == "dwell" else s
            for s in p.segments
        ]
        return _segments(p, segs), c

    return tamper


def _no_dwells(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    return _segments(p, [s for s in p.segments if s.kind == "move"]), c


def _skip_first_flavor(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    """cone → chocolate directly (a real move), vanilla's move and dwell gone."""
    from conebot.trajectory import plan_move

    segs = list(p.segments)
    i = next(k for k, s in enumerate(segs) if s.kind == "move" and s.target == "vanilla")
    j = next(k for k, s in enumerate(segs) if s.kind == "move" and s.target == "chocolate")
    mv = plan_move(segs[i].q_from, segs[j].q_to, c.arm.limits, p.law)
    direct = Segment(
        "move", 0.0, mv.duration, "cone", "chocolate", "to chocolate", mv.q_from, mv.q_to, mv
    )
    plan = _segments(p, [*segs[:i], direct, *segs[j + 1 :]])
    return dataclasses.replace(plan, arrivals=tuple(a for a in p.arrivals if a[0] != "vanilla")), c


def _relabelled(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    return dataclasses.replace(p, order=("mango", "chocolate", "vanilla")), c


def _understated(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    return dataclasses.replace(p, cycle_time_s=p.cycle_time_s - 5.0), c


def _end_moved(which: int, dq: float) -> Callable[[Plan, Cell], tuple[Plan, Cell]]:
    """The first (which = 0) or last (-1) move starts/ends dq rad away from home (joint 1)."""

    def tamper(p: Plan, c: Cell) -> tuple[Plan, Cell]:
        from conebot.trajectory import plan_move

        segs = list(p.segments)
        k = _moves(p)[which]
        s = segs[k]
        off = np.array([dq, 0, 0, 0])
        a, b = (s.q_from + off, s.q_to) if which == 0 else (s.q_from, s.q_to + off)
        mv = plan_move(a, b, c.arm.limits, p.law)
        segs[k] = dataclasses.replace(s, duration_s=mv.duration, q_from=a, q_to=b, move=mv)
        return _segments(p, segs), c

    return tamper


def _last_move_dropped(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    return _segments(p, list(p.segments[:-1])), c


def _last_move_shrunk(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    segs = list(p.segments)
    segs[-1] = dataclasses.replace(segs[-1], duration_s=segs[-1].duration_s * 0.99)
    return _segments(p, segs), c


def _nan_in_profile(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    segs = list(p.segments)
    k = _moves(p)[1]
    mv = segs[k].move
    assert mv is not None
    prof = mv.profile._replace(v=(mv.profile.v[0], math.nan, *mv.profile.v[2:]))
    segs[k] = dataclasses.replace(segs[k], move=dataclasses.replace(mv, profile=prof))
    return dataclasses.replace(p, segments=tuple(segs)), c


def _too_fast(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    segs = list(p.segments)
    k = _moves(p)[1]
    mv = segs[k].move
    assert mv is not None
    fast = mv.slowed(0.9)  # 10 % faster: accelerations × 1/0.81
    segs[k] = dataclasses.replace(segs[k], duration_s=fast.duration, move=fast)
    return _segments(p, segs), c


def _limit_tightened(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    lim = c.arm.limits
    tighter = dataclasses.replace(lim, acceleration=tuple(a * 0.99 for a in lim.acceleration))
    return p, dataclasses.replace(c, arm=dataclasses.replace(c.arm, limits=tighter))


def _tipped(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    segs = list(p.segments)
    k = _moves(p)[0]
    s = segs[k]
    assert s.move is not None
    to = s.q_to + np.array([0, 0, 0, 0.01])
    segs[k] = dataclasses.replace(s, q_to=to, move=dataclasses.replace(s.move, q_to=to))
    return dataclasses.replace(p, segments=tuple(segs)), c


def _arrival_claim(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    arrivals = list(p.arrivals)
    arrivals[2] = (arrivals[2][0], arrivals[2][1] + 1e-6)
    return dataclasses.replace(p, arrivals=tuple(arrivals)), c


def _station_moved(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    st = c.station("chocolate")
    moved = dataclasses.replace(st, options=st.options + np.array([1e-3, 0, 0, 0]))
    return p, dataclasses.replace(c, stations={**c.stations, "chocolate": moved})


def _margin_raised(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    return p, dataclasses.replace(c, singularity_margin_m=1.0)


def _cycle_limit(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    return p, dataclasses.replace(c, max_cycle_s=10.0)


def _extra_stop(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    """A dwell labelled 'mango' inserted at the chocolate station."""
    segs = list(p.segments)
    k = next(i for i, s in enumerate(segs) if s.kind == "dwell" and s.origin == "chocolate")
    fake = dataclasses.replace(segs[k], origin="mango", target="mango", label="dispensing mango")
    return _segments(p, [*segs[: k + 1], fake, *segs[k + 1 :]]), c


def _profile_changed(edit: Callable[[object], object]) -> Callable[[Plan, Cell], tuple[Plan, Cell]]:
    def tamper(p: Plan, c: Cell) -> tuple[Plan, Cell]:
        segs = list(p.segments)
        k = _moves(p)[1]
        mv = segs[k].move
        assert mv is not None
        segs[k] = dataclasses.replace(
            segs[k], move=dataclasses.replace(mv, profile=edit(mv.profile))
        )
        return dataclasses.replace(p, segments=tuple(segs)), c

    return tamper


def _dwell_doubled(p: Plan, c: Cell) -> tuple[Plan, Cell]:
    """vanilla's dwell segment twice in a row: a double portion in a one-vanilla order."""
    segs = list(p.segments)
    k = next(i for i, s in enumerate(segs) if s.kind == "dwell" and s.origin == "vanilla")
    return _segments(p, [*segs[: k + 1], segs[k], *segs[k + 1 :]]), c


def _claim_moved(which: str) -> Callable[[Plan, Cell], tuple[Plan, Cell]]:
    """A move segment's claimed q_from or q_to 0.2 rad from where its motion is (the move
    itself untouched)."""

    def tamper(p: Plan, c: Cell) -> tuple[Plan, Cell]:
        segs = list(p.segments)
        k = _moves(p)[1]
        off = getattr(segs[k], which) + np.array([0.2, 0.0, 0.0, 0.0])
        segs[k] = dataclasses.replace(segs[k], **{which: off})
        return dataclasses.replace(p, segments=tuple(segs)), c

    return tamper


def _falling(prof: object) -> object:
    t = prof.t  # type: ignore[attr-defined]
    return prof._replace(t=(t[0], t[2], t[1], *t[3:]))  # type: ignore[attr-defined]


def _jerk_dropped(prof: object) -> object:
    return prof._replace(j=prof.j[:-1])  # type: ignore[attr-defined]


TAMPERS = {
    "a law's breakpoints out of order": (_profile_changed(_falling), r"law is malformed"),
    "a law's last jerk dropped": (_profile_changed(_jerk_dropped), r"law is malformed"),
    "every dwell cut to 10 %": (_dwells_scaled(0.1), r"rests 0\.3\d+ s at vanilla .* 3 s"),
    "every dwell removed": (_no_dwells, r"rests 0\.000000 s at cone"),
    "first flavor skipped": (_skip_first_flavor, r"visits home → cone → chocolate → mango"),
    "relabelled as another order": (_relabelled, r"order mango chocolate vanilla needs"),
    "cycle time understated by 5 s": (_understated, r"claims a cycle of 38\.\d+ s; its motion"),
    "starts 0.01 rad from home": (_end_moved(0, 0.01), r"does not start at home"),
    "ends 0.01 rad from home": (_end_moved(-1, 0.01), r"does not end at home"),
    "last move dropped": (_last_move_dropped, r"does not end at home"),
    "last move's duration shrunk 1 %": (_last_move_shrunk, r"lasts .* but its move takes"),
    "NaN in a profile": (_nan_in_profile, r"non-finite number"),
    "a move 10 % too fast": (_too_fast, r"acceleration limit exceeded: .* = 1\.234"),
    "an acceleration limit tightened 1 %": (_limit_tightened, r"acceleration limit exceeded"),
    "the cone tips": (_tipped, r"cone tips"),
    "an arrival claimed 1 µrad off": (_arrival_claim, r"plan\.arrivals claims the arm reaches"),
    "a station moved 1 mrad": (_station_moved, r"no station"),
    "the singularity margin raised": (_margin_raised, r"singularity margin .* < required 1 m"),
    "the cycle limit lowered": (_cycle_limit, r"cycle time 43\.\d+ s > max_cycle_s 10 s"),
    "an extra stop claimed": (_extra_stop, r"dwell .dispensing mango. is not at station mango"),
    "a flavor's dwell doubled": (
        _dwell_doubled,
        r"rests 6\.000000 s at vanilla .*longer than .* \(3 s\)",
    ),
    "a move's q_to claimed 0.2 rad off": (_claim_moved("q_to"), r"claims q_to = .* motion is at"),
    "a move's q_from claimed 0.2 rad off": (
        _claim_moved("q_from"),
        r"claims q_from = .* motion is at",
    ),
}


def test_the_untampered_plan_passes(good: Plan, cell: Cell) -> None:
    rep = verify_plan(good, cell)
    assert rep.ok, rep.failures
    assert rep.route == ("home", "cone", "vanilla", "chocolate", "mango", "customer", "home")
    assert rep.dwells_s == pytest.approx((0, 2, 3, 3, 3, 2, 0))
    assert rep.cycle_time_s == pytest.approx(good.cycle_time_s, abs=1e-12)


@pytest.mark.parametrize("name", list(TAMPERS))
def test_every_tampered_plan_is_rejected_naming_what_is_wrong(
    name: str, good: Plan, cell: Cell
) -> None:
    tamper, match = TAMPERS[name]
    plan, c = tamper(good, cell)
    rep = verify_plan(plan, c)  # never raises for a bad plan: it reports
    assert not rep.ok, f"{name}: passed"
    assert any(re.search(match, f) for f in rep.failures), (name, rep.failures)


def test_a_repeated_flavor_is_one_stop_with_both_dwells(cell: Cell) -> None:
    plan = plan_order(["vanilla", "vanilla", "mango"], cell)
    rep = plan.verification
    assert rep is not None and rep.ok
    assert rep.route == ("home", "cone", "vanilla", "mango", "customer", "home")
    assert rep.dwells_s[2] == pytest.approx(6.0)
    first = next(
        i for i, s in enumerate(plan.segments) if s.kind == "dwell" and s.origin == "vanilla"
    )
    short = _segments(plan, [s for i, s in enumerate(plan.segments) if i != first])
    assert any("adds up to 6 s" in f for f in verify_plan(short, cell).failures)


def test_plan_order_refuses_what_fails_and_carries_the_report(compact: Cell) -> None:
    with pytest.raises(InfeasibleError, match=r"fails verification: .*jerk") as info:
        plan_order(["mango"], compact, law="bang-bang")
    rep = info.value.report  # the refused plan's report travels with the error
    assert not rep.ok
    assert any("jerk limit exceeded" in f for f in rep.failures)
    # remove the cone slow-down: the bound is broken
    fast = plan_order(["mango"], dataclasses.replace(compact, cone_accel_max_mps2=None))
    rep2 = verify_plan(fast, compact)
    assert any("cone acceleration" in f for f in rep2.failures)
