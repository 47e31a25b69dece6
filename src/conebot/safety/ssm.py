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

The rule lives once, in :class:`SsmMonitor` (``step`` = one tick); :func:`monitor_plan` runs it
over recorded tracks and the shop's executor (:mod:`conebot.shop`) runs it live on the
people a vision system posts. Live data older than ``stale_after_s`` (the sensor period × N)
binds as :data:`STALE` with rate 0: the arm brakes to a stop along its path.

A tick whose rate is 0 moves nothing; in a dwell time passes at the station and the next move
starts at the rate the monitor allows then. The monitor never waits forever: a cycle delayed
by more than ``max_wait_s`` raises ``InfeasibleError`` ("blocked by person1 since t").
"""

from __future__ import annotations

import bisect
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
from conebot.safety.protective import _safe_rate
from conebot.safety.protective import human_speed as human_speed  # re-exported
from conebot.safety.protective import protective_distance as protective_distance  # re-exported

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


@dataclass(frozen=True, slots=True)
class SsmTick:
    """What one monitor tick measured at real time ``t_s`` and what it did.

    Attributes:
        t_s: Real time of the tick [s].
        sigma: Plan time at the tick, before it advanced [s].
        rate: dσ/dt at the tick, before it changed.
        separation_m: Distance to the binding person [m] (inf: nobody; NaN: told to stop).
        protective_m: That person's S_p for the arm as it is [m].
        binding: The binding person's name ("" for nobody; the ``stop`` reason if given).
        new_sigma: Plan time after the tick [s] (== sigma on the last tick).
        new_rate: Rate after the tick.
        event: The slow-down / stop / resume logged at this tick, or None.
    """
    t_s: float
    sigma: float
    rate: float
    separation_m: float
    protective_m: float
    binding: str
    new_sigma: float
    new_rate: float
    event: SsmEvent | None


TICK_BLOCK = 256
"""Ticks whose people positions :func:`monitor_plan` computes in one vectorised pass."""
STALE = "stale people data"
"""The binding "person" when the people data is too old: the arm brakes to a stop."""


class SsmMonitor:
    """The one SSM tick rule, as state: the offline :func:`monitor_plan` and a live executor
    both call :meth:`step` once per ``tick_s`` with the people present at that instant.

    Args:
        plan: The planned cycle (its path is followed exactly).
        cell: Its cell (geometry, limits).
        params: SSM parameters (default: the cell's ``[ssm]``).

    Attributes:
        sigma: Plan time reached [s].
        rate: Current dσ/dt ∈ [0, 1].
        events: Slow-down / stop / resume log so far.
    """

    def __init__(self, plan: Plan, cell: Cell, params: SsmParams | None = None) -> None:
        self.plan, self.cell = plan, cell
        self.params = p = params if params is not None else cell.ssm
        self._starts, vbound, betas = _move_params(plan, cell, p)
        self._start_list = self._starts.tolist()  # searched every tick: bisect, not numpy
        # a hold (dwell) uses the next move's parameters: the rate it sets is that move's start
        self._vb, self._beta = vbound.copy(), betas.copy()
        for i in range(len(self._starts) - 2, -1, -1):
            if math.isinf(betas[i]):
                self._vb[i], self._beta[i] = self._vb[i + 1], self._beta[i + 1]
        self.sigma, self.rate = 0.0, 0.0
        self.events: list[SsmEvent] = []
        self._mode, self.stopped_since, self.blocker = "full", 0.0, ""
        self._sp_nobody = protective_distance(p, math.inf, 0.0, 0.0, math.inf)

    @property
    def done(self) -> bool:
        """The cycle is complete (σ reached the plan's end)."""
        return self.sigma >= self.plan.cycle_time_s

    def step(self, t: float, centers: ArrayLike = (), radii: ArrayLike = (),
             speeds: Sequence[float] = (), names: Sequence[str] = (), *,
             stop: str = "") -> SsmTick:  # fmt: skip
        """One tick at real time t: measure, then brake or accelerate and advance σ by tick_s.

        Args:
            t: Real time [s] (used for the log and the wait bound).
            centers: Centres of the people present now (K, 3) [m].
            radii: Their radii (K,) [m].
            speeds: Their own measured speeds (K,) [m/s] (default 0: the model's v_h).
            names: Their names (K,) (default "person1", …).
            stop: A reason to brake to a stop whoever is near (:data:`STALE` people data, an
                operator's pause); it binds with rate 0.

        Returns:
            The tick: what was measured at t and the new σ and rate.

        Raises:
            InfeasibleError: When the cycle is later than ``max_wait_s`` ("blocked by …");
                its ``report`` is this tick's measurement (σ and rate unchanged).
        """
        p, plan, sigma, rate = self.params, self.plan, self.sigma, self.rate
        sigma0, T = sigma, plan.cycle_time_s
        k = min(max(bisect.bisect_right(self._start_list, sigma) - 1, 0), len(self._start_list) - 1)
        seg = plan.segments[k]
        holding = seg.move is None  # the arm stands at a station; time passes there
        at_rest = holding or sigma <= seg.start_s or sigma >= T  # q̇ of the plan is 0 here
        vb, beta = float(self._vb[k]), float(self._beta[k])
        c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        d, name, r_safe, sp = math.inf, "", 1.0, self._sp_nobody
        if stop:
            d, name, r_safe = math.nan, stop, 0.0
        elif len(c):  # q at σ from this segment alone (what Plan.evaluate would return)
            mv = seg.move
            q = (seg.q_from if mv is None else
                 mv.q_from + mv.profile.position_at(sigma - seg.start_s) * mv.delta)  # fmt: skip
            dist = separations(self.cell, q, c, np.asarray(radii, dtype=np.float64))
            sp_k = [float(s) for s in speeds] or [0.0] * len(c)
            # the binding person: the one who allows the smallest rate (then the nearest)
            allowed = [_safe_rate(p, float(dk), vb, beta, sk)
                       for dk, sk in zip(dist, sp_k, strict=True)]  # fmt: skip
            j = min(range(len(c)), key=lambda m: (allowed[m], float(dist[m])))
            d, r_safe = float(dist[j]), allowed[j]
            name = names[j] if names else f"person{j + 1}"
            # S_p of the arm as it is: standing, it has speed 0 and stops in no time
            sp = (protective_distance(p, d, 0.0, 0.0, math.inf, sp_k[j]) if at_rest else
                  protective_distance(p, d, rate, vb, beta, sp_k[j]))  # fmt: skip
        if sigma >= T:
            return SsmTick(t, sigma, rate, d, sp, name, sigma, rate, None)
        if t - T > p.max_wait_s:
            since = self.stopped_since if self._mode == "stop" else t
            raise InfeasibleError(
                f"blocked by {self.blocker or 'a person'} since {since:.3f} s: the monitored "
                f"cycle is {t - T:.1f} s late, over ssm.max_wait_s = {p.max_wait_s:g} s",
                SsmTick(t, sigma, rate, d, sp, name, sigma, rate, None),
            )
        dt = p.tick_s
        if at_rest:  # from rest any rate is reachable at once: the plan's q̇ is 0 there
            new_rate = min(1.0, r_safe)
        elif rate > r_safe:
            new_rate = max(rate - beta * dt, 0.0)
        else:
            new_rate = min(rate + beta * dt, min(1.0, r_safe))
        # event log of what the arm does (with hysteresis: slow-down → stop → resume → full
        # speed); a standing arm (a hold) neither slows down nor stops
        kind: EventKind | None = None
        mode = self._mode
        if not holding:
            if mode in ("slow", "full") and new_rate == 0.0:
                kind, self._mode, self.stopped_since = "stop", "stop", t
            elif mode == "full" and new_rate < 1.0:
                kind, self._mode = "slowdown", "slow"
            elif mode == "stop" and new_rate > 0.0:
                kind, self._mode = "resume", "slow"
            elif mode == "slow" and new_rate >= 1.0:
                kind, self._mode = "full-speed", "full"
        event = None
        if kind is not None:
            event = SsmEvent(kind, t, sigma, d, sp, name)
            self.events.append(event)
            self.blocker = name or self.blocker
        # advance σ: in a hold at the pace of time, up to its end, and what is left of the
        # tick at the next move's new rate; in a move by the mean rate over the tick (the rate
        # is piecewise linear), from rest at the new rate. A rate of 0 moves nothing.
        if holding:
            end = seg.start_s + seg.duration_s
            sigma = sigma + dt if sigma + dt <= end else end + new_rate * (sigma + dt - end)
        else:
            sigma += (new_rate if at_rest else 0.5 * (rate + new_rate)) * dt
        self.sigma, self.rate = min(T, sigma), new_rate
        return SsmTick(t, sigma0, rate, d, sp, name, self.sigma, new_rate, event)


def monitor_plan(
    plan: Plan, cell: Cell, obstacles: Sequence[MovingSphere], params: SsmParams | None = None,
) -> SafePlan:
    """Re-time a plan so every person stays at least S_p from the arm (see the module docstring).

    Each tick is one :meth:`SsmMonitor.step` with the people whose tracks run at that instant.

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
    mon = SsmMonitor(plan, cell, params)
    speeds = [o.max_speed for o in obstacles]
    radii = [o.radius for o in obstacles]
    names = [o.name for o in obstacles]
    t, ticks = 0.0, list[SsmTick]()
    block: list[tuple[list[int], FloatArray]] = []
    while True:
        if not block:  # the people for the next TICK_BLOCK ticks at once (t += tick_s each)
            times = np.cumsum(np.array([t] + [mon.params.tick_s] * (TICK_BLOCK - 1)))
            act = [o.active(times) for o in obstacles]
            pos = [o.position(times) for o in obstacles]
            block = [([i for i in range(len(obstacles)) if act[i][n]],
                      np.array([pos[i][n] for i in range(len(obstacles)) if act[i][n]]))
                     for n in range(TICK_BLOCK - 1, -1, -1)]  # fmt: skip
        present, centers = block.pop()
        try:
            tick = mon.step(t, centers.reshape(-1, 3), [radii[i] for i in present],
                            [speeds[i] for i in present], [names[i] for i in present])  # fmt: skip
        except InfeasibleError as exc:
            partial = _safe_plan(plan, [*ticks, exc.report], mon.events)
            raise InfeasibleError(str(exc), partial) from None
        ticks.append(tick)
        if tick.sigma >= plan.cycle_time_s:
            return _safe_plan(plan, ticks, mon.events)
        t += mon.params.tick_s


def _safe_plan(plan: Plan, ticks: list[SsmTick], events: list[SsmEvent]) -> SafePlan:
    t = np.array([k.t_s for k in ticks])
    return SafePlan(
        plan=plan,
        t=t,
        sigma=np.array([k.sigma for k in ticks]),
        rate=np.array([k.rate for k in ticks]),
        separation_m=np.array([k.separation_m for k in ticks]),
        protective_m=np.array([k.protective_m for k in ticks]),
        events=tuple(events),
        cycle_time_s=float(t[-1]),
        delay_s=float(t[-1]) - plan.cycle_time_s,
    )
