"""The people sensor's range against the plan: how near a person must first be seen, and the
moves slowed until the cell's tracker sees that far.

The monitor keeps a person at least S_p away only if it sees them while they are farther. On
every move a person first seen at the edge of what the sensor sees (``[ssm] sensing_range_m``,
or an entry zone's distance from the arm where less) must let the monitor keep full rate:
need = S_p(1; v_fast) + (v_fast + v_b)·(tick + sensor period)
(:func:`~conebot.planning.protective.sensing_need`) ≤ room. The need grows with the move's
peak path speed, so each move has a largest speed that fits (:func:`speed_cap`) and the
planner times it under that (:func:`sensing_limited`); where even a standing start needs more,
the order is refused, naming the range. In full: docs/robot.md, "The sensor's range".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conebot.collision.speeds import point_speed_levers, robot_speed_bound
from conebot.model._jit import python_source
from conebot.model.cell import Cell
from conebot.model.distance import capsule_box_distance, point_box_distance
from conebot.model.shapes import link_capsules
from conebot.planning.legs import CONE_SAFETY, cone_limited, max_cone_accel, shaped_law
from conebot.planning.protective import _sp_terms, braking_rate, braking_rates, sensing_need
from conebot.trajectory import Law
from conebot.trajectory.laws import make_profile
from conebot.trajectory.move import Move, path_bounds
from conebot.trajectory.plan import Plan

PATH_SAMPLES = 65
"""Samples along a move's path for an entry zone's distance (a Lipschitz bound covers the
rest)."""
CAP_SAFETY = 1.0 - 1e-9
"""The cap is applied this much below the exact root, so rounding never lands above it."""


def speed_and_braking(cell: Cell, move: Move) -> tuple[float, float]:
    """(v_b [m/s], β [1/s]) of a move: the monitor's own point-speed bound
    (:func:`~conebot.collision.speeds.robot_speed_bound`'s levers) and braking rate."""
    sdot = move.profile.peak_speed()
    vb = float((np.abs(move.delta) * sdot) @ point_speed_levers(cell))
    beta = braking_rate(move, cell.arm.limits.acceleration, cell.ssm.braking_factor, sdot)
    return vb, beta


def move_need(cell: Cell, move: Move) -> float:
    """How near a person may first be seen on this move at full rate [m] (module docstring)."""
    if move.duration == 0.0:
        return sensing_need(cell.ssm, 0.0, math.inf)
    vb, beta = speed_and_braking(cell, move)
    return sensing_need(cell.ssm, vb, beta)


def path_speed_lever(cell: Cell, q_from: np.ndarray, q_to: np.ndarray) -> float:
    """c [m] with v_b = c·ṡ_peak on the straight path q_from → q_to: the monitor's point-speed
    bound is linear in the path speed."""
    return float(np.abs(q_to - q_from) @ point_speed_levers(cell))


def zone_room(cell: Cell, q_from: np.ndarray, q_to: np.ndarray) -> tuple[float, str]:
    """The smallest distance of an entry zone from the arm along the straight path q_from →
    q_to [m] (a lower bound: sampled, less the Lipschitz term), and that zone's name;
    (inf, "") without zones."""
    zones = cell.ssm.entry_zones
    if not zones:
        return math.inf, ""
    s = np.linspace(0.0, 1.0, PATH_SAMPLES)
    q = q_from + s[:, None] * (q_to - q_from)
    seg, cone = link_capsules(cell.arm, q)
    g = cell.geometry
    a, b = seg[:, :, 0].reshape(-1, 3), seg[:, :, 1].reshape(-1, 3)
    r = np.tile(np.array(g.link_radius), len(s))
    # a point of the arm moves at most c·|ds| along the path (c: the speed bound's lever)
    slack = path_speed_lever(cell, q_from, q_to) * (s[1] - s[0]) / 2
    best, name = math.inf, ""
    for z in zones:
        box = z.box()
        d = min(
            float(np.min(capsule_box_distance(a, b, r, box))),
            float(np.min(point_box_distance(cone, box))) - g.cone_radius,
        )
        if d - slack < best:
            best, name = d - slack, z.name
    return best, name


def room_of(cell: Cell, move: Move) -> tuple[float, str]:
    """How far the sensor sees on this move [m]: the range, or an entry zone's distance where
    less; and what binds (``"sensing range"`` or the zone's name)."""
    zone, name = zone_room(cell, move.q_from, move.q_to)
    R = cell.ssm.sensing_range_m
    return (zone, f"entry zone {name}") if zone < R else (R, "sensing range")


def speed_cap(cell: Cell, move: Move, room: float) -> float:
    """The largest peak path speed ṡ [1/s] at which the move's need fits ``room`` (inf where
    any speed does, 0 where none does: even a standing start needs more)."""
    c = path_speed_lever(cell, move.q_from, move.q_to)
    a_s = path_bounds(move.delta, cell.arm.limits)[1]
    f = cell.ssm.braking_factor

    def need(sdot: float) -> float:
        return sensing_need(cell.ssm, c * sdot, (f - 1.0) * a_s / sdot if sdot > 0 else math.inf)

    if need(0.0) > room:
        return 0.0
    hi = max(move.profile.peak_speed(), 1e-12)
    while need(hi) <= room:
        hi *= 2.0
        if hi > 1e12:
            return math.inf
    lo = 0.0
    for _ in range(200):  # bisection to the last bit: need is increasing in ṡ
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if need(mid) <= room else (lo, mid)
    return lo * CAP_SAFETY


def capped_move(cell: Cell, move: Move, cap: float) -> Move:
    """The move on its path, fastest with its peak path speed ≤ ``cap`` [1/s] and every other
    bound it had: the joints' law with the cap as its speed bound (a bang-bang law becomes a
    trapezoid, the time-optimal law under an acceleration and a speed bound), under the cone
    bound the time-optimal cone law with the cap, and the move slowed uniformly — whichever
    is fastest and within every bound."""
    uniform = move.slowed(move.profile.peak_speed() / cap * CONE_SAFETY)
    v, a, j = path_bounds(move.delta, cell.arm.limits)
    law = move.law
    shape: Law = "trapezoid" if law == "bang-bang" else law
    prof = make_profile(shape, 1.0, min(math.inf if law == "bang-bang" else v, cap), a, j)
    joint = Move(move.q_from.copy(), move.q_to.copy(), prof, law)
    candidates = [uniform]
    limit = cell.cone_accel_max_mps2
    if limit is None:
        candidates.append(joint)
    else:
        candidates.append(cone_limited(cell, joint, refine=False))  # slower only: cap kept
        shaped = shaped_law(cell, joint, v_cap=cap)
        if shaped is not None and max_cone_accel(cell, shaped) <= limit:
            candidates.append(shaped)
    ok = [m for m in candidates if m.profile.peak_speed() <= cap]
    return min(ok or [uniform], key=lambda m: m.duration)


def sensing_limited(cell: Cell, move: Move) -> tuple[Move, float] | str:
    """The move timed so that the people sensor sees far enough on it, and the room it had
    [m]; or why no timing does (naming the range it needs)."""
    room, what = room_of(cell, move)
    if move.duration == 0.0 or not math.isfinite(room) or move_need(cell, move) <= room:
        return move, room
    cap = speed_cap(cell, move, room)
    if cap == 0.0:
        need = sensing_need(cell.ssm, 0.0, math.inf)
        return (
            f"the people sensor must see at least {need:.3g} m from the arm even for the "
            f"slowest move; the {what} gives {room:.3g} m"
        )
    return capped_move(cell, move, cap), room


@dataclass(frozen=True, slots=True)
class SensingReport:
    """The verifier's sensing figures of a plan (each from the plan's motion, nothing taken
    from it).

    Attributes:
        protective_max_m: The largest protective distance S_p at full rate over the moves
            [m] (far-field human speed).
        need_max_m: The largest sensing need (:func:`move_need`) over the moves [m]: how far
            the tracker must see for this plan.
        at: Where that need is: the move's label and start time.
        ok: Every move's need fits its room (the range, or an entry zone's distance).
        failures: One line per move that does not fit.
    """

    protective_max_m: float
    need_max_m: float
    at: str
    ok: bool
    failures: tuple[str, ...]


def sensing_check(plan: Plan, cell: Cell) -> SensingReport:
    """Every move's sensing need against the room the sensor gives on it (module docstring);
    the point-speed bound and β as the monitor derives them from the plan's own moves."""
    p = cell.ssm
    _, vb = robot_speed_bound(cell, plan)
    beta = braking_rates(plan, cell, p)
    sp = python_source(_sp_terms)
    best_sp, best, at, failures = 0.0, 0.0, "", []
    for k, seg in enumerate(plan.segments):
        if seg.move is None or seg.move.duration == 0.0:
            continue
        v, b = float(vb[k]), float(beta[k])
        best_sp = max(
            best_sp,
            float(
                sp(
                    p.human_speed_mps,
                    p.reaction_time_s,
                    1.0,
                    v,
                    b,
                    p.intrusion_m,
                    p.sensor_uncertainty_m,
                    p.robot_uncertainty_m,
                )
            ),
        )
        need = sensing_need(p, v, b)
        where = f"'{seg.label}' at {seg.start_s:.3f} s"
        if need > best:
            best, at = need, where
        room, what = room_of(cell, seg.move)
        if need > room * (1 + 1e-9):
            failures.append(
                f"the people sensor must see {need:.4g} m on {where}; the {what} gives {room:.4g} m"
            )
    return SensingReport(best_sp, best, at, not failures, tuple(failures))
