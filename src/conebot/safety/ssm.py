"""Speed-and-separation monitoring (ISO/TS 15066): re-time a plan around people, path kept.

The protective separation distance (Marvel & Norcross 2017, ISO/TS 15066):

    S_p = v_h·(T_r + T_s) + v_r·T_r + B + C + Z_d + Z_r

with v_h the human speed (1.6 m/s, or 2.0 m/s within 0.5 m), T_r the reaction time, T_s and B
the arm's stopping time and braking distance, C the intrusion distance and Z_d, Z_r the
sensing and robot position uncertainties — every term a field of the cell's ``[ssm]`` table.

**How the plan is re-timed.** The safe motion follows the planned path exactly: at real time
t the arm is at plan time σ(t), with the rate r = dσ/dt ∈ [0, 1] (1 = as planned). Since every
move is a straight joint-space line, the level cone holds at every instant whatever r does.
The rate changes at most at ±β per second; braking at −β keeps every joint's acceleration
within ``braking_factor`` × its planned limit (β = (factor − 1)·a_s / ṡ_peak on each move, so
|q̈| ≤ r²·|q̈_plan| + |q̇_plan|·β ≤ factor·a_j). From rate r the arm stops in T_s = r/β and
travels at most B = v_r·T_s/2, v_r = r·v_bound (a proven bound on the speed of any point of
the arm on that move). So S_p(r) = S_0 + (v_h/β + v_bound·T_r)·r + (v_bound/(2β))·r², with
S_0 = v_h·T_r + C + Z_d + Z_r.

Each tick (``tick_s``) the monitor measures the separation d (exact capsule/sphere distance
from the links and the cone to every person) and computes the largest rate r_safe with
S_p(r_safe) ≤ d − (v_h + v_bound)·tick_s (the last term covers one tick of approach). If
r > r_safe it brakes, else it accelerates back toward min(1, r_safe): slow-down, protective
stop (r = 0: the arm waits, it never moves closer) and resumption to full speed follow from
this one rule, person by person (the one who allows the smallest rate binds). While braking
d − S_p cannot decrease (dS_p/dt ≤ −(v_h + v_r) ≤ ḋ), so the separation stays ≥ S_p at every
instant, provided people move no faster than v_h — and v_h is the larger of the model's speed
and the person's own track speed (plus ``speed_uncertainty_mps``), so it holds for any track
the monitor is given; an independent dense re-check over seeded walkers is in the tests.

A tick whose rate is 0 moves nothing; in a dwell time passes at the station and the next move
starts at the rate the monitor allows then. The monitor never waits forever: a cycle delayed
by more than ``max_wait_s`` raises ``InfeasibleError`` ("blocked by person1 since t").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.errors import InfeasibleError
from conebot.model.shapes import MovingSphere
from conebot.planning.cell import Cell, SsmParams
from conebot.planning.contacts import robot_speed_bound
from conebot.planning.plan import Plan

EventKind = Literal["slowdown", "stop", "resume", "full-speed"]


@dataclass(frozen=True, slots=True)
class SsmEvent:
    """A change of the monitor's behaviour at real time ``t_s``."""

    kind: EventKind
    t_s: float
    plan_time_s: float
    separation_m: float
    protective_distance_m: float
    obstacle: str


@dataclass(frozen=True, slots=True)
class SafePlan:
    """A plan re-timed by the monitor.

    Attributes:
        plan: The original plan (its path is followed exactly).
        t: Real times of the ticks (N,) [s].
        sigma: Plan time reached at each tick (N,) [s].
        rate: dσ/dt at each tick (N,).
        separation_m: Distance from the arm to the binding person at each tick (N,) [m]
            (the one who allows the smallest rate; inf: nobody there).
        protective_m: That person's S_p at each tick (N,) [m] (of a standing arm: speed 0).
        events: Slow-down / stop / resume log.
        cycle_time_s: Real duration of the cycle [s].
        delay_s: Added time over the plan [s].
    """

    plan: Plan
    t: FloatArray
    sigma: FloatArray
    rate: FloatArray
    separation_m: FloatArray
    protective_m: FloatArray
    events: tuple[SsmEvent, ...]
    cycle_time_s: float
    delay_s: float

    def configuration_at(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Configuration (..., 4) and plan time σ at real times t (linear in σ between ticks).

        (Not ``evaluate``: :meth:`Plan.evaluate` returns q and its derivatives in plan time.)
        """
        sig = np.interp(np.asarray(t, dtype=np.float64), self.t, self.sigma)
        return self.plan.evaluate(sig)[0], sig


def _move_params(
    plan: Plan, cell: Cell, params: SsmParams
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per segment: start times, point-speed bound at full rate [m/s], braking rate β [1/s]."""
    starts, vb = robot_speed_bound(cell, plan)
    beta = []
    for seg in plan.segments:
        if seg.move is None:
            beta.append(math.inf)
            continue
        sdot = seg.move.profile.peak_speed()
        d = np.abs(seg.move.delta).tolist()
        a_s = min(a / x for a, x in zip(cell.arm.limits.acceleration, d, strict=True) if x > 0)
        beta.append((params.braking_factor - 1.0) * a_s / sdot if sdot > 0 else math.inf)
    return starts, vb, np.array(beta)


def separations(cell: Cell, q: FloatArray, centers: FloatArray, radii: FloatArray) -> FloatArray:
    """Signed distance [m] from the arm (links 1..4 and the cone) to each of K spheres, (K,).

    Args:
        cell: The cell (arm and link radii).
        q: One configuration (4,) [rad].
        centers: Sphere centres (K, 3) [m].
        radii: Sphere radii (K,) [m].
    """
    from conebot.model.separation import arm_sphere_separations  # compiled: numba on first use

    g = cell.geometry
    return arm_sphere_separations(cell.arm, g.link_radius, g.cone_radius, q, centers, radii)


def human_speed(params: SsmParams, separation: float, track_speed: float = 0.0) -> float:
    """v_h [m/s]: the model's (near or far) speed, or the track's own if it is faster."""
    near = separation < params.near_distance_m
    model = params.human_speed_near_mps if near else params.human_speed_mps
    return max(model, track_speed + params.speed_uncertainty_mps if track_speed > 0 else 0.0)


def protective_distance(params: SsmParams, separation: float, rate: float, v_bound: float,
                        beta: float, track_speed: float = 0.0) -> float:  # fmt: skip
    """S_p for the current rate (see the module docstring); v_h from :func:`human_speed`."""
    vh = human_speed(params, separation, track_speed)
    Tr = params.reaction_time_s
    Ts = 0.0 if math.isinf(beta) else rate / beta
    vr = rate * v_bound
    B = vr * Ts / 2.0
    return (
        vh * (Tr + Ts)
        + vr * Tr
        + B
        + params.intrusion_m
        + params.sensor_uncertainty_m
        + params.robot_uncertainty_m
    )


def _safe_rate(params: SsmParams, d: float, v_bound: float, beta: float,
               track_speed: float = 0.0) -> float:  # fmt: skip
    """Largest r ∈ [0, 1] with S_p(r) ≤ d − (v_h + v_bound)·tick.

    Uses the near-field human speed from twice the near distance on, so that S_p's step at
    the near distance never finds the arm too fast.
    """
    vh = human_speed(params, d - params.near_distance_m, track_speed)
    room = d - (vh + v_bound) * params.tick_s - (
        vh * params.reaction_time_s + params.intrusion_m + params.sensor_uncertainty_m
        + params.robot_uncertainty_m
    )  # fmt: skip
    if room <= 0:
        return 0.0
    if math.isinf(beta):  # not moving: the rate does not matter
        return 1.0
    a = vh / beta + v_bound * params.reaction_time_s
    b = v_bound / (2 * beta)
    if b == 0:
        return min(1.0, room / a) if a > 0 else 1.0
    r = (-a + math.sqrt(a * a + 4 * b * room)) / (2 * b)
    return min(1.0, max(0.0, r))


def monitor_plan(
    plan: Plan, cell: Cell, obstacles: Sequence[MovingSphere], params: SsmParams | None = None,
) -> SafePlan:
    """Re-time a plan so every person stays at least S_p from the arm (see the module docstring).

    Args:
        plan: The planned cycle.
        cell: Its cell (geometry, limits).
        obstacles: Tracked people (spheres); each one's v_h is the larger of the model's speed
            and its track's own (plus ``speed_uncertainty_mps``).
        params: SSM parameters (default: the cell's ``[ssm]``).

    Raises:
        InfeasibleError: When people delay the cycle by more than ``params.max_wait_s``:
            "blocked by person1 since t"; the partial monitored plan is its ``report``.
    """
    p = params if params is not None else cell.ssm
    starts, vbound, betas = _move_params(plan, cell, p)
    T = plan.cycle_time_s
    # a hold (dwell) uses the next move's parameters: the rate it sets is that move's start rate
    nxt_v, nxt_b = vbound.copy(), betas.copy()
    for i in range(len(starts) - 2, -1, -1):
        if math.isinf(betas[i]):
            nxt_v[i], nxt_b[i] = nxt_v[i + 1], nxt_b[i + 1]
    speeds = [o.max_speed for o in obstacles]
    dt = p.tick_s
    t, sigma, rate = 0.0, 0.0, 0.0
    ts, sigs, rates, seps, sps = [], [], [], [], []
    events: list[SsmEvent] = []
    mode, stopped_since, blocker = "full", 0.0, ""
    sp_nobody = protective_distance(p, math.inf, 0.0, 0.0, math.inf)  # logged when nobody is near
    while True:
        k = int(np.clip(np.searchsorted(starts, sigma, side="right") - 1, 0, len(starts) - 1))
        seg = plan.segments[k]
        holding = seg.move is None  # the arm stands at a station; time passes there
        at_rest = holding or sigma <= seg.start_s or sigma >= T  # q̇ of the plan is 0 here
        vb, beta = float(nxt_v[k]), float(nxt_b[k])
        present = [i for i, o in enumerate(obstacles) if o.active(t)]
        d, who, r_safe, sp = math.inf, -1, 1.0, sp_nobody
        if present:
            q = plan.evaluate(np.array([sigma]))[0][0]
            centers = np.array([obstacles[i].position(t) for i in present])
            radii = np.array([obstacles[i].radius for i in present])
            dist = separations(cell, q, centers, radii)
            # the binding person: the one who allows the smallest rate (then the nearest)
            allowed = [_safe_rate(p, float(dk), vb, beta, speeds[i])
                       for dk, i in zip(dist, present, strict=True)]  # fmt: skip
            j = min(range(len(present)), key=lambda m: (allowed[m], float(dist[m])))
            d, who, r_safe = float(dist[j]), present[j], allowed[j]
            # S_p of the arm as it is: standing, it has speed 0 and stops in no time
            sp = (protective_distance(p, d, 0.0, 0.0, math.inf, speeds[who]) if at_rest else
                  protective_distance(p, d, rate, vb, beta, speeds[who]))  # fmt: skip
        ts.append(t)
        sigs.append(sigma)
        rates.append(rate)
        seps.append(d)
        sps.append(sp)
        if sigma >= T:
            break
        if t - T > p.max_wait_s:
            since = stopped_since if mode == "stop" else t
            partial = _safe_plan(plan, ts, sigs, rates, seps, sps, events, T)
            raise InfeasibleError(
                f"blocked by {blocker or 'a person'} since {since:.3f} s: the monitored cycle "
                f"is {t - T:.1f} s late, over ssm.max_wait_s = {p.max_wait_s:g} s",
                partial,
            )
        if at_rest:  # from rest any rate is reachable at once: the plan's q̇ is 0 there
            new_rate = min(1.0, r_safe)
        elif rate > r_safe:
            new_rate = max(rate - beta * dt, 0.0)
        else:
            new_rate = min(rate + beta * dt, min(1.0, r_safe))
        # event log of what the arm does (with hysteresis: slow-down → stop → resume → full
        # speed); a standing arm (a hold) neither slows down nor stops
        kind: EventKind | None = None
        if not holding:
            if mode in ("slow", "full") and new_rate == 0.0:
                kind, mode, stopped_since = "stop", "stop", t
            elif mode == "full" and new_rate < 1.0:
                kind, mode = "slowdown", "slow"
            elif mode == "stop" and new_rate > 0.0:
                kind, mode = "resume", "slow"
            elif mode == "slow" and new_rate >= 1.0:
                kind, mode = "full-speed", "full"
        name = obstacles[who].name if who >= 0 else ""
        if kind is not None:
            events.append(SsmEvent(kind, t, sigma, d, sp, name))
            blocker = name or blocker
        # advance σ: in a hold at the pace of time, up to its end, and what is left of the
        # tick at the next move's new rate; in a move by the mean rate over the tick (the rate
        # is piecewise linear), from rest at the new rate. A rate of 0 moves nothing.
        if holding:
            end = seg.start_s + seg.duration_s
            sigma = sigma + dt if sigma + dt <= end else end + new_rate * (sigma + dt - end)
        else:
            sigma += (new_rate if at_rest else 0.5 * (rate + new_rate)) * dt
        sigma = min(T, sigma)
        rate = new_rate
        t += dt
    return _safe_plan(plan, ts, sigs, rates, seps, sps, events, T)


def _safe_plan(plan: Plan, ts: list[float], sigs: list[float], rates: list[float],
               seps: list[float], sps: list[float], events: list[SsmEvent],
               T: float) -> SafePlan:  # fmt: skip
    return SafePlan(
        plan=plan,
        t=np.array(ts),
        sigma=np.array(sigs),
        rate=np.array(rates),
        separation_m=np.array(seps),
        protective_m=np.array(sps),
        events=tuple(events),
        cycle_time_s=ts[-1],
        delay_s=ts[-1] - T,
    )
