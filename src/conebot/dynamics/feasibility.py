"""Torque feasibility of a plan: the motors against the motion with the growing payload.

The payload it carries is :func:`~conebot.dynamics.payload.payload_schedule`'s.
:func:`torque_check` evaluates :func:`~conebot.dynamics.rnea.inverse_dynamics` at every law
breakpoint and segment boundary (both one-sided limits) and every ``dt`` inside each law piece
(at most :data:`PIECE_SAMPLES` a piece), and reports per joint the peak |τ| / limit and every
interval over it. :func:`torque_time_scale` gives the smallest slow-down k ≥ 1 from which on
every slower play of a move is feasible: played k times slower, a sample's torque is
``A/k² + B/k + c``, so k* comes from the smallest positive root of a quadratic in 1/k.

The rules and the derivation: ``docs/internals.md``, "Torque feasibility".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TypeVar

import numpy as np

from conebot._validate import FloatArray
from conebot.dynamics.payload import Timeline, payload_schedule
from conebot.dynamics.rnea import TorqueTerms, require_dynamics, torque_terms
from conebot.errors import InfeasibleError, InputError
from conebot.model.arm import Arm

CHECK_DT_S = 1e-3
"""Spacing of the dense samples inside a law piece [s], the verifier's..."""
PIECE_SAMPLES = 64
"""...but at most this many per piece: inside a piece q is a cubic in t and τ a smooth
function of it (the steps of q̈, where τ jumps, are the piece ends, always checked)..."""
PIECE_MIN = 8
"""...and at least this many, however short the piece."""
RETIME_ROUNDS = 4
"""The planner's re-timing (from the verifier's torque check) re-verifies the slowed plan
(sampled anew, at other points of the path) and slows again where needed, at most this
often."""
TORQUE_RTOL = 1e-9
"""Relative slack on the torque limit (round-off only)."""
RETIME_MARGIN = 1e-3
"""The planner slows a move by k*·(1 + this): the verifier samples the slower move at other
points of its path, where the torque may be a hair above the samples k* came from."""


@dataclass(frozen=True, slots=True)
class TorqueViolation:
    """An interval in which a joint needs more torque than its motor gives.

    Attributes:
        joint: Joint number, 1..4.
        t_s: When the need is largest [s].
        start_s: Start of the interval [s].
        end_s: End of the interval [s].
        torque_nm: The torque needed then (signed) [N·m].
        limit_nm: The motor's limit [N·m].
    """

    joint: int
    t_s: float
    start_s: float
    end_s: float
    torque_nm: float
    limit_nm: float

    def __str__(self) -> str:
        return (
            f"joint {self.joint} needs {abs(self.torque_nm):.4g} N·m at t = {self.t_s:.3f} s "
            f"(over its limit {self.limit_nm:g} N·m from {self.start_s:.3f} to "
            f"{self.end_s:.3f} s)"
        )


@dataclass(frozen=True, slots=True)
class TorqueReport:
    """What :func:`torque_check` found.

    Attributes:
        ok: No joint over its limit.
        peak_ratio: Per joint the largest |τ| / limit (4 values).
        peak_torque_nm: Per joint the signed torque at that peak [N·m].
        peak_t_s: When each peak occurs [s].
        violations: Every interval over a limit, in time order.
        samples: Instants checked.
        slowdowns: Per move segment, the smallest k ≥ 1 from which that move played k or
            more times slower stays within every limit at these samples (the planner's
            re-timing reads it; see the module docstring); inf where the arm cannot even hold
            still during the move.
    """

    ok: bool
    peak_ratio: tuple[float, ...]
    peak_torque_nm: tuple[float, ...]
    peak_t_s: tuple[float, ...]
    violations: tuple[TorqueViolation, ...]
    samples: int
    slowdowns: tuple[float, ...] = ()


def _samples(plan: Timeline, dt: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Times, q, q̇, q̈ and payload at dense samples and both sides of every breakpoint."""
    if not (math.isfinite(dt) and dt > 0):
        raise InputError.invalid("dt", dt, "finite and > 0 [s]", "argument")
    starts, lo, hi = [], [], []
    for seg in plan.segments:
        if seg.move is None:  # at rest: τ = g(q) + payload term, linear in the payload
            continue
        bp = seg.move.profile.t
        starts += [seg.start_s] * (len(bp) - 1)
        lo += bp[:-1]
        hi += bp[1:]
    # per piece [a, b] of a move starting at t0: t0 + a + (b − a)·k / n for k = 1 … n − 1,
    # n = ceil((b − a) / dt) within [PIECE_MIN, PIECE_SAMPLES]; every piece at once
    a, b = np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64)
    n = np.clip(np.ceil((b - a) / dt), PIECE_MIN, PIECE_SAMPLES).astype(np.int64)
    rows = np.repeat(np.arange(len(n)), n - 1)
    k = np.arange(len(rows)) - np.repeat(np.cumsum(n - 1) - (n - 1), n - 1) + 1
    dense = (np.array(starts, dtype=np.float64) + a)[rows] + (b - a)[rows] * k / n[rows]
    edges = np.asarray(plan.breakpoints)
    t = np.concatenate([dense, edges, edges])
    right = plan.evaluate(np.concatenate([dense, edges]))
    left = plan.evaluate(edges, "left")
    q, qd, qdd = (np.concatenate([r, lf]) for r, lf in zip(right[:3], left[:3], strict=True))
    order = np.argsort(t, kind="stable")
    return t[order], q[order], qd[order], qdd[order]


def _sampled(
    plan: Timeline, arm: Arm, dt: float, payload_kg: float | None = None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    dyn = require_dynamics(arm)
    t, q, qd, qdd = _samples(plan, dt)
    if payload_kg is not None:
        return t, q, qd, qdd, np.full(t.shape, float(payload_kg))
    return t, q, qd, qdd, payload_schedule(plan, dyn.payload, t)


def torque_check(
    plan: Timeline, arm: Arm, dt: float = CHECK_DT_S, *, payload_kg: float | None = None
) -> TorqueReport:
    """Peak torque ratio per joint and every violation of the motor limits over a plan.

    Args:
        plan: The plan (its segments, breakpoints and ``evaluate``).
        arm: The arm, with an inertial model.
        dt: Spacing of the dense samples [s].
        payload_kg: A constant payload held throughout [kg] (a recovery move); default the
            order's growing payload (:func:`payload_schedule`).

    Raises:
        InputError: The arm has no inertial model, or a bad dt.

    Example:
        >>> from conebot.config import load_cell
        >>> from conebot.planning import plan_order
        >>> cell = load_cell("compact")
        >>> torque_check(plan_order(["mango"], cell), cell.arm).ok
        True
    """
    t, q, qd, qdd, m = _sampled(plan, arm, dt, payload_kg)
    limit = require_dynamics(arm).torque_max
    terms = torque_terms(arm, q, qd, qdd, m)
    u = _crossings(terms, limit * (1.0 + TORQUE_RTOL))
    slowdowns = tuple(_k_star(u[lo:hi]) for lo, hi in _move_rows(plan, t))
    tau = terms.inertial + terms.viscous + terms.static
    ratio = np.abs(tau) / limit
    peak = np.argmax(ratio, axis=0)
    over = ratio > 1.0 + TORQUE_RTOL
    violations = []
    for j in range(4):
        idx = np.flatnonzero(over[:, j])
        if idx.size == 0:
            continue
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        for run in runs:
            k = run[np.argmax(ratio[run, j])]
            violations.append(
                TorqueViolation(
                    j + 1,
                    float(t[k]),
                    float(t[run[0]]),
                    float(t[run[-1]]),
                    float(tau[k, j]),
                    float(limit[j]),
                )
            )
    violations.sort(key=lambda v: (v.start_s, v.joint))
    return TorqueReport(
        not violations,
        tuple(float(ratio[peak[j], j]) for j in range(4)),
        tuple(float(tau[peak[j], j]) for j in range(4)),
        tuple(float(t[peak[j]]) for j in range(4)),
        tuple(violations),
        len(t),
        slowdowns,
    )


def _move_rows(plan: Timeline, t: FloatArray) -> list[tuple[int, int]]:
    """Per move segment the rows [lo, hi) of the sorted sample times t inside it (its ends
    included)."""
    return [
        (
            int(np.searchsorted(t, seg.start_s, "left")),
            int(np.searchsorted(t, seg.start_s + seg.duration_s, "right")),
        )
        for seg in plan.segments
        if seg.move is not None
    ]


def _crossings(terms: TorqueTerms, L: FloatArray) -> FloatArray:
    """Per sample and joint the smallest u = 1/k > 0 at which |A u² + B u + c| meets L
    (inf where it never does; NaN where |c| ≥ L already: no slow-down helps)."""
    A, B, c = terms.inertial, terms.viscous, terms.static
    u = np.minimum(_first_crossing(A, B, c - L), _first_crossing(A, B, c + L))
    return np.where(np.abs(c) >= L, np.nan, u)


def _k_star(u: FloatArray) -> float:
    """k* = max(1, 1/min u) of some samples' crossings (inf where one cannot hold still)."""
    if u.size == 0:
        return 1.0
    if np.isnan(u).any():
        return math.inf
    u_star = float(np.min(u))
    return 1.0 if u_star >= 1.0 else 1.0 / u_star


def _first_crossing(A: FloatArray, B: FloatArray, C: FloatArray) -> FloatArray:
    """Smallest positive root u of ``A u² + B u + C = 0`` elementwise (inf where none)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = B * B - 4.0 * A * C
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        qq = -0.5 * (B + np.where(B >= 0, 1.0, -1.0) * sq)
        r1 = np.where(A != 0, qq / A, np.nan)
        r2 = np.where(qq != 0, C / qq, np.nan)
        lin = np.where((A == 0) & (B != 0), -C / B, np.nan)
    roots = np.stack([r1, r2, lin])
    roots = np.where(np.isfinite(roots) & (roots > 0), roots, np.inf)
    out: FloatArray = np.min(roots, axis=0)
    return out


def torque_time_scale(plan: Timeline, arm: Arm, dt: float = CHECK_DT_S) -> float:
    """The smallest uniform slow-down k ≥ 1 of the plan's moves that keeps every motor within
    its limit, k and every slower play (see the module docstring for the derivation).

    Raises:
        InfeasibleError: The arm cannot even hold still somewhere (gravity with the payload,
            plus Coulomb friction, over a limit): names the joint, time, torque and limit.
        InputError: The arm has no inertial model, or a bad dt.
    """
    t, q, qd, qdd, m = _sampled(plan, arm, dt)
    terms = torque_terms(arm, q, qd, qdd, m)
    L = require_dynamics(arm).torque_max * (1.0 + TORQUE_RTOL)
    k = _k_star(_crossings(terms, L))
    if not math.isfinite(k):
        raise _cannot_hold(t, m, terms.static, L)
    return k


def _cannot_hold(t: FloatArray, m: FloatArray, c: FloatArray, L: FloatArray) -> InfeasibleError:
    """The error for the sample where holding the arm still needs the most over its limit."""
    static = np.abs(c) / L
    k, j = np.unravel_index(int(np.argmax(static)), static.shape)
    return InfeasibleError(
        f"joint {j + 1} needs {abs(float(c[k, j])):.4g} N·m to hold the arm at t = "
        f"{float(t[k]):.3f} s (gravity with a {float(m[k]):.4g} kg payload, and friction), "
        f"over its limit {float(L[j]) / (1 + TORQUE_RTOL):g} N·m: no slow-down helps"
    )


_P = TypeVar("_P")


def slowed_plan(plan: _P, scales: Sequence[float]) -> _P:
    """The plan with move i played ``scales[i]`` times slower (dwells kept), re-timed back to
    back; its verification is cleared. Works on any frozen dataclass plan whose segments are
    dataclasses with ``move.slowed(k)`` (:class:`conebot.trajectory.plan.Plan`)."""
    t, segs, i = 0.0, [], 0
    for seg in plan.segments:  # type: ignore[attr-defined]
        if seg.move is not None:
            mv = seg.move.slowed(scales[i]) if scales[i] > 1.0 else seg.move
            i += 1
            segs.append(replace(seg, start_s=t, duration_s=mv.duration, move=mv))
            t += mv.duration
        else:
            segs.append(replace(seg, start_s=t))
            t += seg.duration_s
    return replace(
        plan,
        segments=tuple(segs),
        cycle_time_s=t,  # type: ignore[type-var]
        verification=None,
    )


def move_time_scales(plan: Timeline, arm: Arm, dt: float = CHECK_DT_S) -> list[float]:
    """Per move segment the smallest k ≥ 1 of :func:`torque_time_scale` for that move alone
    (their maximum is the whole plan's uniform k): :attr:`TorqueReport.slowdowns`.

    Raises:
        InfeasibleError: The arm cannot hold still somewhere (names joint, torque and limit).
        InputError: The arm has no inertial model, or a bad dt.
    """
    report = torque_check(plan, arm, dt)
    if all(math.isfinite(k) for k in report.slowdowns):
        return list(report.slowdowns)
    t, q, qd, qdd, m = _sampled(plan, arm, dt)  # the failure path only: find the worst sample
    L = require_dynamics(arm).torque_max * (1.0 + TORQUE_RTOL)
    raise _cannot_hold(t, m, torque_terms(arm, q, qd, qdd, m).static, L)


def torque_verdict(plan: Timeline, arm: Arm) -> tuple[bool, list[str]]:
    """The verifier's torque check: (passed, one failure line per violation)."""
    report = torque_check(plan, arm)
    return report.ok, [f"motor torque exceeded: {v}" for v in report.violations]


def retime_scales(slowdowns: Sequence[float]) -> list[float] | None:
    """The factors by which the planner slows each move, from a torque check's
    :attr:`~TorqueReport.slowdowns`: k*·(1 + :data:`RETIME_MARGIN`) where k* > 1, else 1;
    None when no move needs it."""
    if max(slowdowns, default=1.0) <= 1.0:
        return None
    return [k * (1 + RETIME_MARGIN) if k > 1 else k for k in slowdowns]
