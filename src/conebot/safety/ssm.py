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
within ``braking_factor`` × its planned limit (β = (factor − 1)·a_s / ṡ_peak on each move, ṡ_peak
the exact peak of the move's law, so |q̈| ≤ r²·|q̈_plan| + |q̇_plan|·β ≤ factor·a_j; written once,
:func:`~conebot.planning.protective.braking_rate`). From rate r the arm stops in T_s = r/β and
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

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.collision.speeds import robot_speed_bound
from conebot.errors import InfeasibleError, InputError
from conebot.model._jit import compiled
from conebot.model.cell import Cell, SsmParams
from conebot.model.separation import separation_geometry
from conebot.model.shapes import MovingSphere
from conebot.planning.protective import braking_rates, params_vector, sensed_within
from conebot.planning.protective import human_speed as human_speed  # re-exported
from conebot.planning.protective import protective_distance as protective_distance  # re-exported
from conebot.safety.tick import (
    BLOCKED,
    FINISHED,
    FULL,
    KINDS,
    MODE,
    OUT,
    RATE,
    RUNNING,
    SIGMA,
    SINCE,
    STOPPED,
    _run,
    _step,
    live_arrays,
    people_arrays,
    plan_arrays,
)  # fmt: skip
from conebot.trajectory.plan import Plan

EventKind = Literal["slowdown", "stop", "resume", "full-speed"]
STOP_MERGE_S = 1.0
"""A stop this soon after a resume [s] continues the same stop episode (see
:meth:`SafePlan.stop_episodes`)."""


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
        separation_m: Distance from the arm to the binding person at each tick (N,) [m]:
            the one who allows the smallest rate, who need not be the nearest (a faster
            person farther away can bind), so comparing the nearest person's distance with
            these columns shows false breaches; inf: nobody there.
        protective_m: The binding person's S_p at each tick (N,) [m] (of a standing arm:
            speed 0), not the nearest person's.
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

    def stop_episodes(self, merge_s: float = STOP_MERGE_S) -> tuple[SsmEvent, ...]:
        """The first stop of each protective-stop episode: a stop less than ``merge_s`` after
        the last resume continues the episode (an arm creeping past a person who stands at
        the edge of S_p stops, resumes and stops again every few ticks)."""
        out: list[SsmEvent] = []
        resumed = -math.inf
        for e in self.events:
            if e.kind == "stop" and (not out or e.t_s - resumed >= merge_s):
                out.append(e)
            elif e.kind == "resume":
                resumed = e.t_s
        return tuple(out)

    def configuration_at(self, t: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Configuration (..., 4) and plan time σ at real times t (linear in σ between ticks).

        (Not ``evaluate``: :meth:`Plan.evaluate` returns q and its derivatives in plan time.)
        """
        sig = np.interp(np.asarray(t, dtype=np.float64), self.t, self.sigma)
        return self.plan.evaluate(sig)[0], sig


def _move_params(
    plan: Plan, cell: Cell, params: SsmParams
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per segment: start times, point-speed bound at full rate [m/s], braking rate β [1/s]
    (:func:`~conebot.planning.protective.braking_rates`, the sweep's too)."""
    starts, vb = robot_speed_bound(cell, plan)
    return starts, vb, braking_rates(plan, cell, params)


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
    qv = check_array(q, 4, "separations: q")
    if qv.shape != (4,):
        raise InputError.invalid("q", qv.shape, "one configuration, shape (4,)", "separations")
    c, r, _ = people_arrays(centers, radii, (), "separations")
    return arm_sphere_separations(cell.arm, g.link_radius, g.cone_radius, qv, c, r)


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
    both run it (the compiled kernel ``conebot.safety.tick._tick``): :meth:`step` once
    per ``tick_s`` with the people present at that instant, :func:`monitor_plan` a block of
    recorded ticks at a time.

    Args:
        plan: The planned cycle (its path is followed exactly).
        cell: Its cell (geometry, limits).
        params: SSM parameters (default: the cell's ``[ssm]``).

    Attributes:
        events: Slow-down / stop / resume log so far.
        stopped_since: Real time of the last protective stop [s].
        blocker: Name of the person (or reason) behind the last event.
    """

    def __init__(self, plan: Plan, cell: Cell, params: SsmParams | None = None) -> None:
        self.plan, self.cell = plan, cell
        self.params = p = params if params is not None else cell.ssm
        _, vbound, betas = _move_params(plan, cell, p)
        # a hold (dwell) uses the next move's parameters: the rate it sets is that move's start
        vb, beta = vbound.copy(), betas.copy()
        for i in range(len(vb) - 2, -1, -1):
            if math.isinf(betas[i]):
                vb[i], beta[i] = vb[i + 1], beta[i + 1]
        a, g = plan_arrays(plan, vb, beta), cell.geometry
        # what every kernel call takes first: parameters, geometry, the plan
        self._args = (params_vector(p), separation_geometry(cell.arm, g.link_radius,
                                                            g.cone_radius),
                      a.starts, a.ends, a.hold, a.vb, a.beta, a.q_from, a.delta, a.offsets,
                      a.pieces, a.cycle_s)  # fmt: skip
        self._live = live_arrays(self._args[0], self._args[1], a)  # step's: fewer arguments
        self._state = np.array([0.0, 0.0, FULL, 0.0])  # σ, rate, mode, stopped since
        self._out = np.empty(len(OUT))
        self._kernel: Callable[..., int] | None = None  # _step, bound to the above
        self.events: list[SsmEvent] = []
        self.blocker = ""

    @property
    def sigma(self) -> float:
        """Plan time reached [s]."""
        return float(self._state[SIGMA])

    @property
    def rate(self) -> float:
        """Current dσ/dt ∈ [0, 1]."""
        return float(self._state[RATE])

    @property
    def stopped_since(self) -> float:
        """Real time of the last protective stop [s] (0 before the first)."""
        return float(self._state[SINCE])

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
        c, r, v = people_arrays(centers, radii, speeds, "SsmMonitor.step")
        who = names if isinstance(names, (list, tuple)) else [*names]  # str() of the binding one
        if who and len(who) != len(c):
            raise InputError.invalid("names", len(who), f"{len(c)} (one per centre) or none",
                                     "SsmMonitor.step")  # fmt: skip
        if self._kernel is None:  # on the first tick (numba loads then), not at construction
            self._kernel = functools.partial(compiled(_step), *self._live, self._state)
        t = float(t)
        status = self._kernel(t, c, r, v, 1 if stop else 0, self._out)
        row = self._out.tolist()
        j = int(row[4])
        name = stop or ((str(who[j]) if who else f"person{j + 1}") if j >= 0 else "")
        return self._tick_record(t, row, name, status)

    def _tick_record(self, t: float, row: list[float], name: str, status: int) -> SsmTick:
        """The :class:`SsmTick` of a kernel's output row (as a list; logging its event); raises
        when the row is BLOCKED."""
        sigma, rate, d, sp, _, new_sigma, new_rate, kind = row
        if status == BLOCKED:
            since = self.stopped_since if self._state[MODE] == STOPPED else t
            raise InfeasibleError(
                f"blocked by {self.blocker or 'a person'} since {since:.3f} s: the monitored "
                f"cycle is {t - self.plan.cycle_time_s:.1f} s late, over ssm.max_wait_s = "
                f"{self.params.max_wait_s:g} s",
                SsmTick(t, sigma, rate, d, sp, name, sigma, rate, None),
            )
        event = None
        if kind:
            event = SsmEvent(KINDS[int(kind)], t, sigma, d, sp, name)  # type: ignore[arg-type]
            self.events.append(event)
            self.blocker = name or self.blocker
        return SsmTick(t, sigma, rate, d, sp, name, new_sigma, new_rate, event)


def monitor_plan(
    plan: Plan, cell: Cell, obstacles: Sequence[MovingSphere], params: SsmParams | None = None,
    seen_within_m: float = math.inf,
) -> SafePlan:
    """Re-time a plan so every person stays at least S_p from the arm (see the module docstring).

    The ticks run the monitor's rule (:class:`SsmMonitor`) with the people whose tracks run at
    each instant, :data:`TICK_BLOCK` ticks per call of the compiled loop.

    Args:
        plan: The planned cycle.
        cell: Its cell (geometry, limits).
        obstacles: Tracked people (spheres); each one's v_h is the larger of the model's speed
            and its track's own (plus ``speed_uncertainty_mps``).
        params: SSM parameters (default: the cell's ``[ssm]``).
        seen_within_m: A simulated sensor's range [m]: a person farther from the arm is not
            seen (the safety sweep's, :mod:`conebot.sweep.safety`); the live monitor sees all.

    Raises:
        InfeasibleError: When people delay the cycle by more than ``params.max_wait_s``:
            "blocked by person1 since t"; the partial monitored plan is its ``report``.
    """
    mon = SsmMonitor(plan, cell, params)
    if math.isfinite(seen_within_m):
        mon._args = (sensed_within(mon.params, seen_within_m), *mon._args[1:])
    speeds = np.array([o.max_speed for o in obstacles], dtype=np.float64)
    radii = np.array([o.radius for o in obstacles], dtype=np.float64)
    names = [o.name for o in obstacles]
    K, dt = len(obstacles), mon.params.tick_s
    t, rows, times_done = 0.0, list[FloatArray](), list[FloatArray]()
    while True:  # the people for the next TICK_BLOCK ticks at once (t += tick_s each)
        times = np.cumsum(np.array([t] + [dt] * (TICK_BLOCK - 1)))
        centers = np.zeros((TICK_BLOCK, K, 3))
        active = np.zeros((TICK_BLOCK, K), dtype=np.bool_)
        for i, o in enumerate(obstacles):
            active[:, i] = o.active(times)
            if active[:, i].any():
                centers[active[:, i], i] = o.position(times[active[:, i]])
        out = np.empty((TICK_BLOCK, len(OUT)))
        n, status = _run(*mon._args, mon._state, times, centers, active, radii, speeds, out)
        rows.append(out[:n])
        times_done.append(times[:n])
        for i in np.flatnonzero(out[:n, 7]).tolist() + ([n - 1] if status == BLOCKED else []):
            j = int(out[i, 4])
            try:
                mon._tick_record(float(times[i]), out[i].tolist(), names[j] if j >= 0 else "",
                                 status if i == n - 1 else RUNNING)  # fmt: skip
            except InfeasibleError as exc:
                partial = _safe_plan(plan, np.concatenate(times_done), np.concatenate(rows),
                                     mon.events)  # fmt: skip
                raise InfeasibleError(str(exc), partial) from None
        if status == FINISHED:
            return _safe_plan(plan, np.concatenate(times_done), np.concatenate(rows), mon.events)
        t = float(times[-1]) + dt


def _safe_plan(plan: Plan, t: FloatArray, rows: FloatArray, events: list[SsmEvent]
               ) -> SafePlan:  # fmt: skip
    """The monitored plan from the ticks' times (N,) and kernel output rows (N, 8)."""
    return SafePlan(
        plan=plan,
        t=t,
        sigma=rows[:, 0].copy(),
        rate=rows[:, 1].copy(),
        separation_m=rows[:, 2].copy(),
        protective_m=rows[:, 3].copy(),
        events=tuple(events),
        cycle_time_s=float(t[-1]),
        delay_s=float(t[-1]) - plan.cycle_time_s,
    )
