"""The protective separation distance S_p and the safe rate: ISO/TS 15066's formulas.

S_p = v_h·(T_r + T_s) + v_r·T_r + B + C + Z_d + Z_r (Marvel & Norcross 2017), with the arm's
stopping time T_s = r/β and braking distance B = v_r·T_s/2 at rate r (see
:mod:`conebot.safety.ssm`, whose tick rule applies them). Every term is a field of the cell's
``[ssm]`` table, except the braking rate β of each move, which :func:`braking_rates` derives
from the arm's limits and the move's time law — once, for the monitor and the safety sweep's
re-check (:mod:`conebot.sweep.safety`) alike.

The formulas are written once, as compiled kernels (:mod:`conebot.model._jit`) over the
parameters packed by :func:`params_vector`: the SSM tick (:mod:`conebot.safety.tick`) calls
them in its compiled loop, and the functions below call the same kernels from Python.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.model._jit import kernel, python_source
from conebot.model.cell import Cell, SsmParams
from conebot.trajectory.move import Move
from conebot.trajectory.plan import Plan

PARAMS = (
    "human_speed_mps",
    "human_speed_near_mps",
    "near_distance_m",
    "reaction_time_s",
    "intrusion_m",
    "sensor_uncertainty_m",
    "robot_uncertainty_m",
    "braking_factor",
    "tick_s",
    "speed_uncertainty_mps",
    "max_wait_s",
)
"""The :class:`SsmParams` fields in the order of :func:`params_vector` (then :data:`SEEN`)."""
VH, VH_NEAR, NEAR, TR, INTRUSION, ZD, ZR, BRAKING, TICK, SPEED_UNC, MAX_WAIT = range(len(PARAMS))
SEEN = len(PARAMS)
"""Index of the simulated tracker's range in the vector: the monitor ignores a person farther
than this (inf, everyone, in :func:`params_vector`; :func:`sensed_within` sets it for the
recorded-track simulations whose sensor sees only so far)."""


@functools.lru_cache(maxsize=64)
def params_vector(params: SsmParams) -> FloatArray:
    """The parameters as the kernels read them: a float64 vector in the order of :data:`PARAMS`
    (built once per parameter set; callers must not write to it)."""
    return np.array([float(getattr(params, n)) for n in PARAMS] + [math.inf], dtype=np.float64)


def sensed_within(params: SsmParams, range_m: float) -> FloatArray:
    """:func:`params_vector` for a simulated sensor that sees people only within ``range_m``
    of the arm (a new vector; the live monitor never uses one: it acts on everyone it is
    given)."""
    P = params_vector(params).copy()
    P[SEEN] = float(range_m)
    return P


@kernel
def _vh(
    P: FloatArray, separation: float, track_speed: float
) -> float:  # pragma: no cover - compiled by numba
    """v_h [m/s]: the model's (near or far) speed, or the track's own if it is faster."""
    model = P[VH_NEAR] if separation < P[NEAR] else P[VH]
    return float(max(model, track_speed + P[SPEED_UNC] if track_speed > 0 else 0.0))


@kernel
def _sp_terms(
    vh: float, Tr: float, rate: float, v_bound: float, beta: float, C: float, Zd: float, Zr: float
) -> float:  # pragma: no cover - compiled by numba
    """S_p [m] from its terms at rate r (see the module docstring): the formula, once."""
    Ts = 0.0 if math.isinf(beta) else rate / beta
    vr = rate * v_bound
    B = vr * Ts / 2.0
    return float(vh * (Tr + Ts) + vr * Tr + B + C + Zd + Zr)


@kernel
def _sp(
    P: FloatArray, separation: float, rate: float, v_bound: float, beta: float, track_speed: float
) -> float:  # pragma: no cover - compiled by numba
    """S_p [m] at rate r with the cell's terms; v_h from ``_vh``."""
    return _sp_terms(
        _vh(P, separation, track_speed), P[TR], rate, v_bound, beta, P[INTRUSION], P[ZD], P[ZR]
    )


@kernel
def _rate(
    P: FloatArray, d: float, v_bound: float, beta: float, track_speed: float
) -> float:  # pragma: no cover - compiled by numba
    """Largest r ∈ [0, 1] with S_p(r) ≤ d − (v_h + v_bound)·tick (see ``_safe_rate``)."""
    vh = _vh(P, d - P[NEAR], track_speed)
    room = d - (vh + v_bound) * P[TICK] - (vh * P[TR] + P[INTRUSION] + P[ZD] + P[ZR])
    if room <= 0:
        return 0.0
    if math.isinf(beta):  # not moving: the rate does not matter
        return 1.0
    a = vh / beta + v_bound * P[TR]
    b = v_bound / (2 * beta)
    if b == 0:
        return min(1.0, room / a) if a > 0 else 1.0
    r = (-a + math.sqrt(a * a + 4 * b * room)) / (2 * b)
    return float(min(1.0, max(0.0, r)))


@kernel
def _sp_many(
    P: FloatArray,
    separation: FloatArray,
    rate: FloatArray,
    v_bound: FloatArray,
    beta: FloatArray,
    track_speed: FloatArray,
    out: FloatArray,
) -> None:  # pragma: no cover - compiled by numba
    """out[i] = ``_sp`` of the i-th entries (all (N,))."""
    for i in range(out.shape[0]):
        out[i] = _sp(P, separation[i], rate[i], v_bound[i], beta[i], track_speed[i])


def protective_distances(
    params: SsmParams,
    separation: ArrayLike,
    rate: ArrayLike,
    v_bound: ArrayLike,
    beta: ArrayLike,
    track_speed: ArrayLike = 0.0,
) -> FloatArray:
    """:func:`protective_distance` elementwise over broadcast arrays [m] (one compiled loop).

    Example:
        >>> from conebot.model.cell import SsmParams
        >>> protective_distances(SsmParams(), [1.0, 0.3], 0.5, 1.2, 3.0).round(6).tolist()
        [0.606667, 0.713333]
    """
    args = np.broadcast_arrays(
        *(np.asarray(x, dtype=np.float64) for x in (separation, rate, v_bound, beta, track_speed))
    )
    d, r, v, b, s = (np.array(a, dtype=np.float64).ravel() for a in args)  # own, writeable
    out = np.empty(d.shape[0])
    _sp_many(params_vector(params), d, r, v, b, s, out)
    return out.reshape(args[0].shape)


def human_speed(params: SsmParams, separation: float, track_speed: float = 0.0) -> float:
    """v_h [m/s]: the model's (near or far) speed, or the track's own if it is faster."""
    return float(_vh(params_vector(params), float(separation), float(track_speed)))


def protective_distance(
    params: SsmParams,
    separation: float,
    rate: float,
    v_bound: float,
    beta: float,
    track_speed: float = 0.0,
) -> float:
    """S_p [m] for the current rate (see the module docstring); v_h from :func:`human_speed`."""
    return float(
        _sp(
            params_vector(params),
            float(separation),
            float(rate),
            float(v_bound),
            float(beta),
            float(track_speed),
        )
    )


def _safe_rate(
    params: SsmParams, d: float, v_bound: float, beta: float, track_speed: float = 0.0
) -> float:
    """Largest r ∈ [0, 1] with S_p(r) ≤ d − (v_h + v_bound)·tick.

    Uses the near-field human speed from twice the near distance on, so that S_p's step at
    the near distance never finds the arm too fast.
    """
    return float(
        _rate(params_vector(params), float(d), float(v_bound), float(beta), float(track_speed))
    )


def braking_rate(
    move: Move,
    acceleration: Sequence[float],
    braking_factor: float,
    peak_speed: float | None = None,
) -> float:
    """β [1/s]: how fast the monitor may change a move's rate r = dσ/dt, braking or resuming.

    On the move q = q_from + Δq·s(σ), so q̈ = Δq·(s̈·r² + ṡ·ṙ). With |Δq_j·s̈| ≤ a_j (the plan
    keeps its limits) and |ṙ| ≤ β, every joint stays within ``braking_factor``·a_j when
    β·|Δq_j|·ṡ_peak ≤ (factor − 1)·a_j for all j, that is

        β = (factor − 1)·a_s / ṡ_peak,  a_s = min_j a_j / |Δq_j|,

    with ṡ_peak the exact supremum of |ṡ| over the whole move
    (:meth:`~conebot.trajectory.profile.Profile.peak_speed`: breakpoints *and* the velocity's
    turning points inside jerk pieces; the breakpoints alone miss a peak inside a piece and
    give a larger, unproven β).

    Args:
        move: The move.
        acceleration: Joint acceleration limits a_j (4,) [rad/s²].
        braking_factor: Multiple of the limits braking may use (> 1).
        peak_speed: ṡ_peak where the caller has it (``move.profile.peak_speed()``).

    Returns:
        β [1/s]; inf when nothing moves (the rate does not matter then).

    Example:
        >>> from conebot import seed_arm
        >>> from conebot.trajectory.move import plan_move
        >>> lim = seed_arm().limits  # 10 °/s²: a_s = (π/18)/(π/2) = 1/9 for 90° on joint 1
        >>> m = plan_move([0, 0, 0, 0], [math.pi / 2, 0, 0, 0], lim, "bang-bang")
        >>> round(braking_rate(m, lim.acceleration, 2.0), 9)  # (2 − 1)·a_s / √a_s
        0.333333333
    """
    sdot = move.profile.peak_speed() if peak_speed is None else peak_speed
    d = np.abs(move.delta).tolist()
    a_s = min((a / x for a, x in zip(acceleration, d, strict=True) if x > 0), default=math.inf)
    return (braking_factor - 1.0) * a_s / sdot if sdot > 0 else math.inf


def braking_rates(plan: Plan, cell: Cell, params: SsmParams) -> FloatArray:
    """:func:`braking_rate` of each segment of a plan (N,) [1/s]; inf for a dwell.

    The SSM monitor (:mod:`conebot.safety.ssm`) brakes at these rates and the safety sweep's
    re-check (:mod:`conebot.sweep.safety`) computes S_p with them: one formula, so the sweep
    certifies the monitor under the monitor's own assumption.
    """
    acc = cell.arm.limits.acceleration
    return np.array(
        [
            math.inf if seg.move is None else braking_rate(seg.move, acc, params.braking_factor)
            for seg in plan.segments
        ],
        dtype=np.float64,
    )


def sensing_need(params: SsmParams, v_bound: float, beta: float) -> float:
    """How near a person may first be seen on a move, with the arm at full rate [m].

    The monitor keeps the rate at 1 for a person at separation d while
    S_p(1) ≤ d − (v_h + v_b)·tick (its rule, :mod:`conebot.safety.ssm`). The need takes v_h
    as the faster of the model's two speeds, v_fast = max(``human_speed_mps``,
    ``human_speed_near_mps``): the monitor uses a track's own largest speed where that is
    more, and a person who runs the last metre (2.0 m/s near the hazard) has that speed on
    their whole track; ISO 13855's 1.6 m/s far away would under-state it. A person who
    crossed the sensor's edge just after a frame is seen one ``sensor_period_s`` later, up to
    (v_fast + v_b)·period nearer, so that is added:

        need = S_p(1; v_fast) + (v_fast + v_b)·(tick + period).

    A person tracked faster than v_fast is outside the plan's guarantee (the monitor still
    brakes for them from the first tick).

    Args:
        params: The SSM parameters.
        v_bound: The move's point-speed bound at full rate [m/s] (0 for a standing arm).
        beta: Its braking rate [1/s] (inf for a standing arm).

    Example:
        >>> from conebot.model.cell import SsmParams
        >>> round(sensing_need(SsmParams(), 0.0, math.inf), 6)  # 2·0.1 + 0.07 + 2·(0.005 + 1/30)
        0.346667
    """
    p = params
    v = max(p.human_speed_mps, p.human_speed_near_mps)
    sp = python_source(_sp_terms)  # the kernel's own Python: a one-shot command loads no numba
    S = sp(
        v,
        p.reaction_time_s,
        1.0,
        v_bound,
        beta,
        p.intrusion_m,
        p.sensor_uncertainty_m,
        p.robot_uncertainty_m,
    )
    return float(S + (v + v_bound) * (p.tick_s + p.sensor_period_s))
