"""The SSM tick rule as one compiled kernel, and the loop that runs it over recorded tracks.

``_tick`` is the rule of :mod:`conebot.safety.ssm` (measure the separation, brake or
accelerate, log the change, advance σ) for one tick; :class:`~conebot.safety.ssm.SsmMonitor`
calls it once per live tick, and ``_run`` calls it for a block of recorded ticks in one
compiled loop (no Python per tick). There is one rule: both paths run this code.

The plan travels as :class:`PlanArrays` (segments, their braking parameters and the
constant-jerk pieces of each move's profile), the SSM parameters as
:func:`~conebot.planning.protective.params_vector`, and the monitor's state as a float vector
(σ, rate, mode, stopped-since). Names, events and errors are built in Python from the codes
the kernels return.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model._jit import c_array, kernel
from conebot.model.separation import _separations
from conebot.planning.protective import MAX_WAIT, SEEN, TICK, _rate, _sp
from conebot.trajectory.plan import Plan

FULL, SLOW, STOPPED = 0.0, 1.0, 2.0
"""Modes of the event log's hysteresis (state[2])."""
KINDS = ("", "slowdown", "stop", "resume", "full-speed")
"""Event kinds by the code a tick returns (0: no event)."""
SLOWDOWN_EVENT, STOP_EVENT, RESUME_EVENT, FULL_SPEED_EVENT = 1, 2, 3, 4
"""The codes of :data:`KINDS`."""
SIGMA, RATE, MODE, SINCE = range(4)
"""Indices into the monitor's state vector."""
OUT = ("sigma", "rate", "separation", "protective", "binding", "new_sigma", "new_rate", "event")
"""Columns of a tick's output row (binding: index of the binding person, −1 for nobody)."""
RUNNING, FINISHED, BLOCKED = 0, 1, 2
"""What a tick or a block of ticks ended with."""


@dataclass(frozen=True, slots=True)
class PlanArrays:
    """A plan as the tick kernel reads it (built once per monitor).

    Attributes:
        starts: Segment start times (S,) [s].
        ends: Segment end times (S,) [s].
        hold: 1 for a dwell (the arm stands), 0 for a move (S,).
        vb: Point-speed bound at full rate (S,) [m/s] (a dwell: the next move's).
        beta: Braking rate β (S,) [1/s] (a dwell: the next move's).
        q_from: Start configuration of each segment (S, 4) [rad].
        delta: Joint displacement of each move (S, 4) [rad] (0 for a dwell).
        offsets: Start of each segment's pieces in the piece arrays (S + 1,).
        pieces: Breakpoint t, p, v, a and the piece's jerk (0 after the last) (5, P).
        cycle_s: The plan's cycle time [s].
    """

    starts: FloatArray
    ends: FloatArray
    hold: FloatArray
    vb: FloatArray
    beta: FloatArray
    q_from: FloatArray
    delta: FloatArray
    offsets: npt.NDArray[np.int64]
    pieces: FloatArray
    cycle_s: float


def plan_arrays(plan: Plan, vb: FloatArray, beta: FloatArray) -> PlanArrays:
    """Pack a plan and its per-segment speed bounds and braking rates (dwells: the next move's).

    Raises:
        InputError: A plan without segments, or a move whose profile has no piece (the
            kernels trust the layout; the planner never builds either).
    """
    if not plan.segments:
        raise InputError.invalid("segments", (), "at least one", "SSM plan")
    starts, ends, hold, qf, dl, offsets = [], [], [], [], [], [0]
    cols: list[list[float]] = [[], [], [], [], []]
    for seg in plan.segments:
        starts.append(seg.start_s)
        ends.append(seg.start_s + seg.duration_s)
        mv = seg.move
        hold.append(1.0 if mv is None else 0.0)
        qf.append(seg.q_from if mv is None else mv.q_from)
        dl.append(np.zeros(4) if mv is None else mv.delta)
        if mv is not None:
            pr = mv.profile
            if len(pr.t) < 2 or len(pr.j) != len(pr.t) - 1:
                raise InputError.invalid(
                    "profile",
                    f"{len(pr.t)} breakpoints, {len(pr.j)} jerks",
                    "K + 1 ≥ 2 and K",
                    f"SSM plan: segment {len(starts) - 1}",
                )
            for c, x in zip(cols, (pr.t, pr.p, pr.v, pr.a, (*pr.j, 0.0)), strict=True):
                c.extend(float(v) for v in x)
        offsets.append(len(cols[0]))
    return PlanArrays(
        np.array(starts),
        np.array(ends),
        np.array(hold),
        np.array(vb, dtype=np.float64),
        np.array(beta, dtype=np.float64),
        np.array(qf, dtype=np.float64).reshape(-1, 4),
        np.array(dl, dtype=np.float64).reshape(-1, 4),
        np.array(offsets, dtype=np.int64),
        np.array(cols, dtype=np.float64).reshape(5, -1),
        float(plan.cycle_time_s),
    )


def people_arrays(
    centers: ArrayLike, radii: ArrayLike, speeds: ArrayLike, where: str
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Centres (K, 3), radii (K,) and speeds (K,; 0 when none are given) as the compiled
    kernels read them; the kernels trust their shapes, so they are checked here."""
    try:
        c, r, v = c_array(centers), _floats(radii), _floats(speeds)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: people must be numeric ({exc})") from None
    if c.size == 0:
        c = np.zeros((0, 3))
    if c.ndim != 2 or c.shape[1] != 3:
        raise InputError.invalid("centers", c.shape, "shape (K, 3)", where)
    k = (len(c),)
    v = np.zeros(k) if v.size == 0 else v
    if r.shape != k or v.shape != k:
        raise InputError.invalid(
            "radii, speeds",
            (r.shape, v.shape),
            f"shape ({len(c)},) each (one per centre; speeds may be empty)",
            where,
        )
    return c, r, v


def _floats(x: ArrayLike) -> FloatArray:
    """A flat list of numbers as a float64 array by ``np.fromiter`` (half the cost of
    ``np.asarray`` for the live loop's lists of speeds); anything else by :func:`c_array`."""
    if isinstance(x, list):
        try:
            return np.fromiter(x, np.float64, len(x))
        except (TypeError, ValueError):
            pass  # nested, or not numbers: c_array converts it or raises its own error
    out: FloatArray = c_array(x)
    return out


@kernel
def _bisect_right(
    a: FloatArray, lo: int, hi: int, x: float
) -> int:  # pragma: no cover - compiled by numba
    """bisect.bisect_right(a, x, lo, hi): the first index in [lo, hi) whose value is > x."""
    while lo < hi:
        mid = (lo + hi) // 2
        if x < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@kernel
def _position(
    pieces: FloatArray, lo: int, hi: int, t: float
) -> float:  # pragma: no cover - compiled by numba
    """Profile.position_at for the profile stored in pieces[:, lo:hi], operation by operation."""
    T = pieces[0]
    tc = min(max(t, 0.0), T[hi - 1])
    # the piece: bisect_right − 1 over the breakpoints, at most the last piece (hi − 2)
    k = min(max(_bisect_right(T, lo, hi, tc) - 1, lo), hi - 2)
    tau = tc - T[k]
    return float(
        pieces[1, k]
        + pieces[2, k] * tau
        + pieces[3, k] * tau * tau / 2
        + pieces[4, k] * tau**3.0 / 6
    )


@kernel
def _tick(
    P: FloatArray,
    geo: FloatArray,
    starts: FloatArray,
    ends: FloatArray,
    hold: FloatArray,
    vb_s: FloatArray,
    beta_s: FloatArray,
    q_from: FloatArray,
    delta: FloatArray,
    offsets: npt.NDArray[np.int64],
    pieces: FloatArray,
    T: float,
    state: FloatArray,
    t: float,
    centers: FloatArray,
    radii: FloatArray,
    speeds: FloatArray,
    stop: int,
    out: FloatArray,
) -> int:  # pragma: no cover - compiled by numba
    """One tick at real time t with the K people in centers/radii/speeds; fills out (8,) (see
    :data:`OUT`), updates state, returns RUNNING, FINISHED (σ was at the end: nothing moved) or
    BLOCKED (the wait bound: nothing moved)."""
    sigma, rate = state[SIGMA], state[RATE]
    k = min(max(_bisect_right(starts, 0, starts.shape[0], sigma) - 1, 0), starts.shape[0] - 1)
    holding = hold[k] > 0.0
    at_rest = holding or sigma <= starts[k] or sigma >= T  # q̇ of the plan is 0 here
    vb, beta = vb_s[k], beta_s[k]
    d, j, r_safe, sp = math.inf, -1, 1.0, _sp(P, math.inf, 0.0, 0.0, math.inf, 0.0)
    if stop:
        d, r_safe = math.nan, 0.0
    elif centers.shape[0] > 0:  # q at σ from this segment alone (what Plan.evaluate gives)
        q = np.empty(4)
        if holding:
            for i in range(4):
                q[i] = q_from[k, i]
        else:
            s = _position(pieces, offsets[k], offsets[k + 1], sigma - starts[k])
            for i in range(4):
                q[i] = q_from[k, i] + s * delta[k, i]
        dist = np.empty(centers.shape[0])
        _separations(q, geo, centers, radii, dist)
        best = math.inf
        for m in range(centers.shape[0]):  # the binding person: smallest rate, then nearest
            if dist[m] > P[SEEN]:
                continue  # beyond a simulated sensor's range: not seen (never live)
            a = _rate(P, dist[m], vb, beta, speeds[m])
            if j < 0 or a < best or (a == best and dist[m] < d):
                j, best, d = m, a, dist[m]
        if j >= 0:
            r_safe = best
            # S_p of the arm as it is: standing, it has speed 0 and stops in no time
            sp = (
                _sp(P, d, 0.0, 0.0, math.inf, speeds[j])
                if at_rest
                else _sp(P, d, rate, vb, beta, speeds[j])
            )
    out[0], out[1], out[2], out[3], out[4] = sigma, rate, d, sp, j
    out[5], out[6], out[7] = sigma, rate, 0.0
    if sigma >= T:
        return FINISHED
    if t - T > P[MAX_WAIT]:
        return BLOCKED
    dt = P[TICK]
    if at_rest:  # from rest any rate is reachable at once: the plan's q̇ is 0 there
        new_rate = min(1.0, r_safe)
    elif rate > r_safe:
        new_rate = max(rate - beta * dt, 0.0)
    else:
        new_rate = min(rate + beta * dt, min(1.0, r_safe))
    # event log (hysteresis: slow-down → stop → resume → full speed); a hold logs nothing
    mode, kind = state[MODE], 0
    if not holding:
        if (mode == SLOW or mode == FULL) and new_rate == 0.0:
            kind, state[MODE], state[SINCE] = STOP_EVENT, STOPPED, t
        elif mode == FULL and new_rate < 1.0:
            kind, state[MODE] = SLOWDOWN_EVENT, SLOW
        elif mode == STOPPED and new_rate > 0.0:
            kind, state[MODE] = RESUME_EVENT, SLOW
        elif mode == SLOW and new_rate >= 1.0:
            kind, state[MODE] = FULL_SPEED_EVENT, FULL
    # advance σ: in a hold at the pace of time, up to its end, and what is left of the tick
    # at the next move's new rate; in a move by the mean rate over the tick (the rate is
    # piecewise linear), from rest at the new rate. A rate of 0 moves nothing.
    if holding:
        end = ends[k]
        sigma = sigma + dt if sigma + dt <= end else end + new_rate * (sigma + dt - end)
    else:
        sigma += (new_rate if at_rest else 0.5 * (rate + new_rate)) * dt
    state[SIGMA], state[RATE] = min(T, sigma), new_rate
    out[5], out[6], out[7] = state[SIGMA], new_rate, kind
    return RUNNING


@kernel
def _step(
    P: FloatArray,
    geo: FloatArray,
    segments: FloatArray,
    moves: FloatArray,
    offsets: npt.NDArray[np.int64],
    pieces: FloatArray,
    T: float,
    state: FloatArray,
    t: float,
    centers: FloatArray,
    radii: FloatArray,
    speeds: FloatArray,
    stop: int,
    out: FloatArray,
) -> int:  # pragma: no cover - compiled by numba
    """``_tick`` with the plan's per-segment arrays stacked (:func:`live_arrays`): the live
    step's call, 14 arguments instead of 19 (numba's dispatch costs ~50 ns an argument)."""
    return _tick(
        P,
        geo,
        segments[0],
        segments[1],
        segments[2],
        segments[3],
        segments[4],
        moves[0],
        moves[1],
        offsets,
        pieces,
        T,
        state,
        t,
        centers,
        radii,
        speeds,
        stop,
        out,
    )


def live_arrays(P: FloatArray, geo: FloatArray, a: PlanArrays) -> tuple[Any, ...]:
    """What ``_step`` takes before the state: the parameters, the geometry, the plan's (5, S)
    segment rows (starts, ends, hold, vb, beta) and (2, S, 4) moves (q_from, delta), the
    pieces' offsets and rows and the cycle time."""
    segments = np.ascontiguousarray(np.stack([a.starts, a.ends, a.hold, a.vb, a.beta]))
    moves = np.ascontiguousarray(np.stack([a.q_from, a.delta]))
    return P, geo, segments, moves, a.offsets, a.pieces, a.cycle_s


@kernel
def _run(
    P: FloatArray,
    geo: FloatArray,
    starts: FloatArray,
    ends: FloatArray,
    hold: FloatArray,
    vb_s: FloatArray,
    beta_s: FloatArray,
    q_from: FloatArray,
    delta: FloatArray,
    offsets: npt.NDArray[np.int64],
    pieces: FloatArray,
    T: float,
    state: FloatArray,
    times: FloatArray,
    centers: FloatArray,
    active: npt.NDArray[np.bool_],
    radii: FloatArray,
    speeds: FloatArray,
    out: FloatArray,
) -> tuple[int, int]:  # pragma: no cover - compiled by numba
    """``_tick`` at each of the N times with the people active then (centers (N, K, 3),
    active (N, K)); out (N, 8) with the binding column as the person's index in K. Returns
    (ticks done, status): it stops after a FINISHED or BLOCKED tick (that tick included)."""
    K = radii.shape[0]
    c, r, v = np.empty((K, 3)), np.empty(K), np.empty(K)
    index = np.empty(K, dtype=np.int64)
    for i in range(times.shape[0]):
        m = 0
        for p in range(K):
            if active[i, p]:
                c[m, 0], c[m, 1], c[m, 2] = centers[i, p, 0], centers[i, p, 1], centers[i, p, 2]
                r[m], v[m], index[m] = radii[p], speeds[p], p
                m += 1
        status = _tick(
            P,
            geo,
            starts,
            ends,
            hold,
            vb_s,
            beta_s,
            q_from,
            delta,
            offsets,
            pieces,
            T,
            state,
            times[i],
            c[:m],
            r[:m],
            v[:m],
            0,
            out[i],
        )
        if out[i, 4] >= 0:
            out[i, 4] = index[int(out[i, 4])]
        if status != RUNNING:
            return i + 1, status
    return times.shape[0], RUNNING
