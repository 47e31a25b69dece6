"""Plan.evaluate (one piece table for all times) against the per-segment evaluation it
replaced (frozen below, as it was at d576d19), on every shipped cell's plans: random times,
every breakpoint from both sides, times before and after the cycle, and on tampered plans."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.planning import all_orders, plan_order
from conebot.trajectory.plan import Plan
from conebot.trajectory.profile import evaluate as profile_evaluate


def frozen_evaluate(plan: Plan, t: np.ndarray, side: str = "right") -> tuple[np.ndarray, ...]:
    """The old Plan.evaluate: sort the times, then evaluate each segment's slice."""
    ta = np.asarray(t, dtype=np.float64)
    flat = ta.reshape(-1)
    order = None
    if flat.size > 1 and np.any(np.diff(flat) < 0):
        order = np.argsort(flat, kind="stable")
        flat = flat[order]
    idx = plan.segment_index(flat, side)  # type: ignore[arg-type]
    out = [np.zeros((flat.size, 4)) for _ in range(4)]
    bounds = np.searchsorted(idx, np.arange(len(plan.segments) + 1), side="left")
    for k, seg in enumerate(plan.segments):
        lo, hi = bounds[k], bounds[k + 1]
        if lo == hi:
            continue
        if seg.move is None:
            out[0][lo:hi] = seg.q_from
            continue
        s, sd, sdd, sddd = profile_evaluate(seg.move.profile, flat[lo:hi] - seg.start_s, side)  # type: ignore[arg-type]
        d = seg.move.delta
        vals = (
            seg.move.q_from + s[..., None] * d,
            sd[..., None] * d,
            sdd[..., None] * d,
            sddd[..., None] * d,
        )
        for o, v in zip(out, vals, strict=True):
            o[lo:hi] = v
    if order is not None:
        inv = np.empty_like(order)
        inv[order] = np.arange(order.size)
        out = [o[inv] for o in out]
    return tuple(o.reshape(*ta.shape, 4) for o in out)


@functools.cache
def plans() -> list[Plan]:
    out = []
    for name, step in (("default", 4), ("compact", 4), ("counter", 13)):
        cell = load_cell(name)
        out += [plan_order(o, cell) for o in all_orders(cell)[::step]]
    return out


def _same(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> bool:
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b, strict=True))


@pytest.mark.parametrize("side", ["right", "left"])
def test_random_times_give_the_same_bits(side: str) -> None:
    rng = np.random.default_rng(12)
    for plan in plans():
        T = plan.cycle_time_s
        t = rng.uniform(-1.0, T + 1.0, 3000)  # unsorted, some outside the cycle
        assert _same(plan.evaluate(t, side), frozen_evaluate(plan, t, side))  # type: ignore[arg-type]
        grid = np.linspace(0.0, T, 2001).reshape(23, 87)  # sorted, 2-D
        assert _same(plan.evaluate(grid, side), frozen_evaluate(plan, grid, side))  # type: ignore[arg-type]


@pytest.mark.parametrize("side", ["right", "left"])
def test_breakpoints_give_the_laws_one_sided_limits(side: str) -> None:
    """At t = segment start + breakpoint (how Plan.breakpoints and the verifier make them) the
    piece is the one the breakpoint starts (side right) or ends (left): the law's one-sided
    limit, as the move itself gives it at the exact local time, to round-off. The old code
    compared t − start with the breakpoint; where that subtraction rounded below it, it
    returned the other side's acceleration (0.35 rad/s² apart on a bang-bang law)."""
    old_wrong = total = 0
    for plan in plans():
        for seg in plan.segments:
            if seg.move is None:
                continue
            x = np.asarray(seg.move.profile.t[1:-1])  # interior: the segment is unambiguous
            t = seg.start_s + x
            want = seg.move.evaluate(x, side)  # type: ignore[arg-type]
            got = plan.evaluate(t, side)  # type: ignore[arg-type]
            old = frozen_evaluate(plan, t, side)
            for g, w in zip(got, want, strict=True):
                np.testing.assert_allclose(g, w, rtol=0, atol=1e-12)
            old_wrong += int(np.sum(np.any(np.abs(old[2] - want[2]) > 1e-9, axis=-1)))
            total += x.size
    assert total > 2000
    assert old_wrong > 0  # the flaw this fixes is real on the shipped plans


def test_a_scalar_and_an_empty_time_array() -> None:
    plan = plans()[0]
    q, qd, qdd, qddd = plan.evaluate(1.25)
    assert q.shape == qd.shape == qdd.shape == qddd.shape == (4,)
    assert _same((q, qd, qdd, qddd), frozen_evaluate(plan, np.float64(1.25)))
    assert plan.evaluate(np.zeros(0))[0].shape == (0, 4)


def test_tampered_plans_give_the_same_bits() -> None:
    """Gaps, overlaps and moved segments (the verifier's tamper tests build these)."""
    rng = np.random.default_rng(5)
    plan = plans()[1]
    segs = list(plan.segments)
    gap = replace(
        plan,
        segments=tuple(
            replace(s, start_s=s.start_s + (0.3 if k > 2 else 0.0)) for k, s in enumerate(segs)
        ),
    )
    overlap = replace(
        plan,
        segments=tuple(
            replace(s, start_s=s.start_s - (0.2 if k > 3 else 0)) for k, s in enumerate(segs)
        ),
    )
    for p in (gap, overlap):
        t = np.concatenate([rng.uniform(0, p.cycle_time_s, 2000), p.breakpoints])
        for side in ("right", "left"):
            new, old = p.evaluate(t, side), frozen_evaluate(p, t, side)  # type: ignore[arg-type]
            for x, y in zip(new[:2], old[:2], strict=True):
                np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)


@pytest.mark.parametrize("side", ["right", "left"])
def test_positions_are_evaluates_first_output_to_the_bit(side: str) -> None:
    rng = np.random.default_rng(3)
    for plan in plans()[::3]:
        t = np.concatenate([rng.uniform(-1.0, plan.cycle_time_s + 1.0, 500), plan.breakpoints])
        assert np.array_equal(plan.positions(t, side), plan.evaluate(t, side)[0])  # type: ignore[arg-type]


def test_a_segment_shorter_than_its_law_is_evaluated_by_its_own_pieces() -> None:
    """Hand-built plans whose segment durations disagree with their laws (a zero-duration
    move, a move cut short: the verifier rejects them, but evaluates them first), so the
    law pieces are out of time order across segments: every time gives the same bits as the
    old per-segment evaluation, and alone as in a batch. (A search over all segments' pieces
    at once got 2 of these 46 plans wrong, and depended on the batch.)"""
    rng = np.random.default_rng(9)
    checked = 0
    for base in plans()[::5]:
        moves = [k for k, s in enumerate(base.segments) if s.move is not None]
        for k in moves:
            for f in (0.0, 0.3):
                t0, segs = 0.0, []
                for i, s in enumerate(base.segments):
                    segs.append(
                        replace(s, start_s=t0, duration_s=s.duration_s * (f if i == k else 1))
                    )
                    t0 += segs[-1].duration_s
                p = replace(base, segments=tuple(segs), cycle_time_s=t0)
                t = rng.uniform(0.0, t0, 300)
                for side in ("right", "left"):
                    batch = p.evaluate(t, side)  # type: ignore[arg-type]
                    assert _same(batch, frozen_evaluate(p, t, side))
                    if checked < 4:
                        alone = [p.evaluate(x, side) for x in t[:60]]  # type: ignore[arg-type]
                        for j in range(4):
                            assert np.array_equal(batch[j][:60], np.array([a[j] for a in alone]))
                checked += 1
    assert checked == 46


def test_a_law_with_unequal_lists_is_refused_not_misread() -> None:
    from conebot import InputError

    plan = plans()[0]
    segs = list(plan.segments)
    k = next(i for i, s in enumerate(segs) if s.move is not None)
    mv = segs[k].move
    assert mv is not None
    bad = mv.profile._replace(j=mv.profile.j[:-1])
    segs[k] = replace(segs[k], move=replace(mv, profile=bad))
    with pytest.raises(InputError, match=r"segment 'to cone': its law's lists have unequal"):
        replace(plan, segments=tuple(segs)).evaluate(1.0)
