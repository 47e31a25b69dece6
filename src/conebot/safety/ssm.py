"""Speed-and-separation monitoring (ISO/TS 15066): re-time a plan around people, path kept.

The safe motion follows the plan's path exactly, at plan time σ(t) with the rate r = dσ/dt in
[0, 1], changed by at most ±β per second (:func:`~conebot.planning.protective.braking_rate`).
Each tick the monitor measures every person's separation d and takes the largest rate r_safe
with S_p(r_safe) ≤ d − (v_h + v_bound)·tick (:mod:`conebot.planning.protective`): it brakes
when r > r_safe, else accelerates back toward min(1, r_safe) — slow-down, protective stop and
resumption from this one rule, the person who allows the smallest rate binding. The rule
lives once, in :class:`SsmMonitor` (``step`` = one tick): :func:`monitor_plan` runs it over
recorded tracks, the shop's executor live. Stale live data binds as :data:`STALE` (rate 0);
a cycle delayed over ``max_wait_s`` raises ``InfeasibleError``. The proof that the separation
stays ≥ S_p, and the model's limits: docs/collision.md, "The monitor's rule".
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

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
from conebot.safety.safe_plan import SafePlan, SsmEvent, safe_plan_of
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
)
from conebot.trajectory.plan import Plan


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
        self._args = (
            params_vector(p),
            separation_geometry(cell.arm, g.link_radius, g.cone_radius),
            a.starts,
            a.ends,
            a.hold,
            a.vb,
            a.beta,
            a.q_from,
            a.delta,
            a.offsets,
            a.pieces,
            a.cycle_s,
        )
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

    def step(
        self,
        t: float,
        centers: ArrayLike = (),
        radii: ArrayLike = (),
        speeds: Sequence[float] = (),
        names: Sequence[str] = (),
        *,
        stop: str = "",
    ) -> SsmTick:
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
            raise InputError.invalid(
                "names", len(who), f"{len(c)} (one per centre) or none", "SsmMonitor.step"
            )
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
    plan: Plan,
    cell: Cell,
    obstacles: Sequence[MovingSphere],
    params: SsmParams | None = None,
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
                mon._tick_record(
                    float(times[i]),
                    out[i].tolist(),
                    names[j] if j >= 0 else "",
                    status if i == n - 1 else RUNNING,
                )
            except InfeasibleError as exc:
                partial = safe_plan_of(
                    plan, np.concatenate(times_done), np.concatenate(rows), mon.events
                )
                raise InfeasibleError(str(exc), partial) from None
        if status == FINISHED:
            return safe_plan_of(plan, np.concatenate(times_done), np.concatenate(rows), mon.events)
        t = float(times[-1]) + dt
