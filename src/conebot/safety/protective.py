"""The protective separation distance S_p and the safe rate: ISO/TS 15066's formulas.

S_p = v_h·(T_r + T_s) + v_r·T_r + B + C + Z_d + Z_r (Marvel & Norcross 2017), with the arm's
stopping time T_s = r/β and braking distance B = v_r·T_s/2 at rate r (see
:mod:`conebot.safety.ssm`, whose tick rule applies them). Every term is a field of the cell's
``[ssm]`` table.
"""

from __future__ import annotations

import math

from conebot.planning.cell import SsmParams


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
