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
this one rule. While braking d − S_p cannot decrease (dS_p/dt ≤ −(v_h + v_r) ≤ ḋ), so the
separation stays ≥ S_p at every instant, provided people move no faster than v_h; an
independent dense re-check is in the tests.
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
from conebot.model.shapes import link_capsules
from conebot.planning.cell import Cell, SsmParams
from conebot.planning.plan import Plan
from conebot.safety.contacts import robot_speed_bound
from conebot.safety.distance import capsule_sphere_distance
from conebot.safety.obstacles import MovingSphere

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
        separation_m: Smallest person–arm distance at each tick (N,) [m] (inf: nobody).
        protective_m: S_p at each tick (N,) [m].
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
        sdot = max(abs(v) for v in seg.move.profile.v)
        d = np.abs(seg.move.delta).tolist()
        a_s = min(a / x for a, x in zip(cell.arm.limits.acceleration, d, strict=True) if x > 0)
        beta.append((params.braking_factor - 1.0) * a_s / sdot if sdot > 0 else math.inf)
    return starts, vb, np.array(beta)


def separation(cell: Cell, q: FloatArray, centers: FloatArray,
               radii: FloatArray) -> tuple[float, int]:  # fmt: skip
    """Smallest signed distance [m] from links 1..4 and the cone to K spheres, and which one.

    Args:
        cell: The cell (arm and link radii).
        q: One configuration (4,) [rad].
        centers: Sphere centres (K, 3) [m], K ≥ 1.
        radii: Sphere radii (K,) [m].

    Returns:
        ``(distance, k)``: the smallest distance and the index of the nearest sphere.
    """
    seg, cone = link_capsules(cell.arm, q)
    g = cell.geometry
    a = np.vstack([seg[:, 0], cone])  # the cone is a capsule of length 0
    b = np.vstack([seg[:, 1], cone])
    r = np.array([*g.link_radius, g.cone_radius])
    D = capsule_sphere_distance(a[:, None], b[:, None], r[:, None], centers[None], radii[None])
    k = int(np.argmin(D))
    return float(D.flat[k]), k % centers.shape[0]


def protective_distance(params: SsmParams, separation: float, rate: float, v_bound: float,
                        beta: float) -> float:  # fmt: skip
    """S_p for the current rate (see the module docstring)."""
    vh = (
        params.human_speed_near_mps
        if separation < params.near_distance_m
        else params.human_speed_mps
    )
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


def _safe_rate(params: SsmParams, d: float, v_bound: float, beta: float) -> float:
    """Largest r ∈ [0, 1] with S_p(r) ≤ d − (v_h + v_bound)·tick.

    Uses the near-field human speed from twice the near distance on, so that S_p's step at
    the near distance never finds the arm too fast.
    """
    near = d < 2.0 * params.near_distance_m
    vh = params.human_speed_near_mps if near else params.human_speed_mps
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
    *, max_time_s: float | None = None,
) -> SafePlan:  # fmt: skip
    """Re-time a plan so every person stays at least S_p from the arm (see the module docstring).

    Args:
        plan: The planned cycle.
        cell: Its cell (geometry, limits).
        obstacles: Tracked people (spheres).
        params: SSM parameters (default: the cell's, else :class:`SsmParams`).
        max_time_s: Give up (raise) if the cycle is not finished by then (default: plan
            duration + 10 × the tracks' span).
    """
    p = params if params is not None else cell.ssm
    starts, vbound, betas = _move_params(plan, cell, p)
    T = plan.cycle_time_s
    horizon = (
        max_time_s if max_time_s is not None else T + 10 * max([o.t_last for o in obstacles] + [T])
    )
    # a dwell uses the next move's parameters: the rate it sets is the one that move starts at
    nxt_v, nxt_b = vbound.copy(), betas.copy()
    for i in range(len(starts) - 2, -1, -1):
        if math.isinf(betas[i]):
            nxt_v[i], nxt_b[i] = nxt_v[i + 1], nxt_b[i + 1]
    dt = p.tick_s
    t, sigma, rate = 0.0, 0.0, 0.0  # the first tick sets the start rate (the arm is at rest)
    ts, sigs, rates, seps, sps = [], [], [], [], []
    events: list[SsmEvent] = []
    mode = "full"
    while True:
        k = int(np.searchsorted(starts, sigma, side="right") - 1)
        k = min(max(k, 0), len(starts) - 1)
        moving = not math.isinf(betas[k]) and sigma > 0.0
        vb, beta = float(nxt_v[k]), float(nxt_b[k])
        present = [o for o in obstacles if o.active(t)]
        names = [o.name for o in present]
        q = plan.evaluate(np.array([sigma]))[0][0]
        d, who = math.inf, -1
        if present:
            centers = np.array([o.position(t) for o in present])
            d, who = separation(cell, q, centers, np.array([o.radius for o in present]))
        # S_p of the arm as it is: a standing arm (a dwell) has speed 0 and stops in no time;
        # the next move's bound only decides the rate that move may start at (below)
        sp = protective_distance(p, d, rate, vb, beta) if moving else protective_distance(
            p, d, 0.0, 0.0, math.inf
        )
        ts.append(t)
        sigs.append(sigma)
        rates.append(rate)
        seps.append(d)
        sps.append(sp)
        if sigma >= T:
            break
        if t > horizon:
            raise InfeasibleError(
                f"the monitored cycle is not finished after {t:.1f} s (plan {T:.1f} s): a person "
                "stays inside the protective separation distance"
            )
        r_safe = _safe_rate(p, d, vb, beta)
        if not moving:  # a dwell: the arm is at rest, the rate only matters for the next move
            new_rate = min(1.0, r_safe)
        elif rate > r_safe:
            new_rate = max(rate - beta * dt, 0.0)
        else:
            new_rate = min(rate + beta * dt, min(1.0, r_safe))
        # event log (with hysteresis: slow-down → stop → resume → full speed), of what the
        # arm does: a standing arm (a dwell) neither slows down nor stops
        who_name = names[who] if who >= 0 else ""
        kind: EventKind | None = None
        if not moving:
            pass
        elif mode == "full" and new_rate < 1.0:
            kind, mode = "slowdown", "slow"
        if moving and mode in ("slow", "full") and new_rate == 0.0:
            kind, mode = "stop", "stop"
        elif mode == "stop" and new_rate > 0.0:
            kind, mode = "resume", "slow"
        elif mode == "slow" and new_rate >= 1.0:
            kind, mode = "full-speed", "full"
        if kind is not None:
            events.append(SsmEvent(kind, t, sigma, d, sp, who_name))
        # advance: σ moves by the mean rate over the tick (rate is piecewise linear); dwells
        # run at their own pace, the arm being at rest
        sigma = min(T, sigma + (0.5 * (rate + new_rate) if moving else 1.0) * dt)
        rate = new_rate
        t += dt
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
