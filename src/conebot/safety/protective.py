"""The protective separation distance S_p and the safe rate: ISO/TS 15066's formulas.

S_p = v_h·(T_r + T_s) + v_r·T_r + B + C + Z_d + Z_r (Marvel & Norcross 2017), with the arm's
stopping time T_s = r/β and braking distance B = v_r·T_s/2 at rate r (see
:mod:`conebot.safety.ssm`, whose tick rule applies them). Every term is a field of the cell's
``[ssm]`` table.

The formulas are written once, as compiled kernels (:mod:`conebot.model._jit`) over the
parameters packed by :func:`params_vector`: the SSM tick (:mod:`conebot.safety.tick`) calls
them in its compiled loop, and the functions below call the same kernels from Python.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.model._jit import kernel
from conebot.planning.cell import SsmParams

PARAMS = ("human_speed_mps", "human_speed_near_mps", "near_distance_m", "reaction_time_s",
          "intrusion_m", "sensor_uncertainty_m", "robot_uncertainty_m", "braking_factor",
          "tick_s", "speed_uncertainty_mps", "max_wait_s")  # fmt: skip
"""The :class:`SsmParams` fields in the order of :func:`params_vector`."""
VH, VH_NEAR, NEAR, TR, INTRUSION, ZD, ZR, BRAKING, TICK, SPEED_UNC, MAX_WAIT = range(len(PARAMS))


@functools.lru_cache(maxsize=64)
def params_vector(params: SsmParams) -> FloatArray:
    """The parameters as the kernels read them: a float64 vector in the order of :data:`PARAMS`
    (built once per parameter set; callers must not write to it)."""
    return np.array([float(getattr(params, n)) for n in PARAMS], dtype=np.float64)


@kernel
def _vh(P: FloatArray, separation: float, track_speed: float
        ) -> float:  # pragma: no cover - compiled by numba  # fmt: skip
    """v_h [m/s]: the model's (near or far) speed, or the track's own if it is faster."""
    model = P[VH_NEAR] if separation < P[NEAR] else P[VH]
    return float(max(model, track_speed + P[SPEED_UNC] if track_speed > 0 else 0.0))


@kernel
def _sp(P: FloatArray, separation: float, rate: float, v_bound: float, beta: float,
        track_speed: float) -> float:  # pragma: no cover - compiled by numba  # fmt: skip
    """S_p [m] at rate r (see the module docstring); v_h from ``_vh``."""
    vh = _vh(P, separation, track_speed)
    Tr = P[TR]
    Ts = 0.0 if math.isinf(beta) else rate / beta
    vr = rate * v_bound
    B = vr * Ts / 2.0
    return float(vh * (Tr + Ts) + vr * Tr + B + P[INTRUSION] + P[ZD] + P[ZR])


@kernel
def _rate(P: FloatArray, d: float, v_bound: float, beta: float,
          track_speed: float) -> float:  # pragma: no cover - compiled by numba  # fmt: skip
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
def _sp_many(P: FloatArray, separation: FloatArray, rate: FloatArray, v_bound: FloatArray,
             beta: FloatArray, track_speed: FloatArray, out: FloatArray
             ) -> None:  # pragma: no cover - compiled by numba  # fmt: skip
    """out[i] = ``_sp`` of the i-th entries (all (N,))."""
    for i in range(out.shape[0]):
        out[i] = _sp(P, separation[i], rate[i], v_bound[i], beta[i], track_speed[i])


def protective_distances(params: SsmParams, separation: ArrayLike, rate: ArrayLike,
                         v_bound: ArrayLike, beta: ArrayLike, track_speed: ArrayLike = 0.0
                         ) -> FloatArray:  # fmt: skip
    """:func:`protective_distance` elementwise over broadcast arrays [m] (one compiled loop).

    Example:
        >>> from conebot.planning.cell import SsmParams
        >>> protective_distances(SsmParams(), [1.0, 0.3], 0.5, 1.2, 3.0).round(6).tolist()
        [0.606667, 0.713333]
    """
    args = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64)
                                 for x in (separation, rate, v_bound, beta, track_speed)))
    d, r, v, b, s = (np.array(a, dtype=np.float64).ravel() for a in args)  # own, writeable
    out = np.empty(d.shape[0])
    _sp_many(params_vector(params), d, r, v, b, s, out)
    return out.reshape(args[0].shape)


def human_speed(params: SsmParams, separation: float, track_speed: float = 0.0) -> float:
    """v_h [m/s]: the model's (near or far) speed, or the track's own if it is faster."""
    return float(_vh(params_vector(params), float(separation), float(track_speed)))


def protective_distance(params: SsmParams, separation: float, rate: float, v_bound: float,
                        beta: float, track_speed: float = 0.0) -> float:  # fmt: skip
    """S_p [m] for the current rate (see the module docstring); v_h from :func:`human_speed`."""
    return float(_sp(params_vector(params), float(separation), float(rate), float(v_bound),
                     float(beta), float(track_speed)))  # fmt: skip


def _safe_rate(params: SsmParams, d: float, v_bound: float, beta: float,
               track_speed: float = 0.0) -> float:  # fmt: skip
    """Largest r ∈ [0, 1] with S_p(r) ≤ d − (v_h + v_bound)·tick.

    Uses the near-field human speed from twice the near distance on, so that S_p's step at
    the near distance never finds the arm too fast.
    """
    return float(_rate(params_vector(params), float(d), float(v_bound), float(beta),
                       float(track_speed)))  # fmt: skip
