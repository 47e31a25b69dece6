"""Recovery moves: from wherever the arm is (measured) to home, or to a discard station.

After a stop, a cancel, a driver fault or a crash the arm stands somewhere on (or near) the
path it was following, not at a station. :func:`plan_recovery` plans a verified move from that
measured configuration to the goal with the planner's own legs (straight, through a via
around a singular set, or a detour around a fixture) at slower limits
(:data:`RECOVERY_SCALE` of the joints' velocity and acceleration), and checks it with the
verifier (:func:`~conebot.planning.verify.verify_plan` with a
:class:`~conebot.planning.stops.Recovery`): limits, the cone no less level than it is now,
the singularity margin, every fixture's clearance, the motors' torque with what the arm holds.
If no recovery verifies it raises, naming the link and the fixture in the way.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import check_array
from conebot.dynamics.feasibility import RETIME_ROUNDS, retime_scales, slowed_plan
from conebot.errors import InfeasibleError
from conebot.model.cell import Cell
from conebot.planning.detours import detour_leg
from conebot.planning.legs import Leg, best_leg, cone_limited
from conebot.planning.planner import default_law
from conebot.planning.sensing import sensing_limited
from conebot.planning.stops import Recovery
from conebot.planning.verify import verify_plan
from conebot.trajectory import Law
from conebot.trajectory.plan import Plan, Segment

RECOVERY_SCALE = 0.5
"""A recovery moves at this fraction of each joint's velocity and acceleration limits."""
START = "recovery"
"""The first arrival's name in a recovery plan (the measured configuration is no station)."""


def slower_cell(cell: Cell, scale: float = RECOVERY_SCALE) -> Cell:
    """The cell with its joints' velocity, acceleration and jerk limits scaled by ``scale``."""
    lim = cell.arm.limits
    slow = replace(
        lim,
        velocity=tuple(v * scale for v in lim.velocity),
        acceleration=tuple(a * scale for a in lim.acceleration),
        jerk=tuple(j * scale for j in lim.jerk),
    )
    return replace(cell, arm=replace(cell.arm, limits=slow))


def _plan_of(
    cell: Cell, q0: np.ndarray, goal: str, qg: np.ndarray, leg: Leg | None, law: Law
) -> Plan:
    segs: list[Segment] = []
    t, slowdown = 0.0, 0.0
    moves = leg.moves if leg is not None else ()
    for k, mv0 in enumerate(moves):
        mv = cone_limited(cell, mv0, refine=True)
        slowdown += mv.duration - mv0.duration
        seen = sensing_limited(cell, mv)  # the people sensor's range, as for every plan
        if isinstance(seen, str):
            raise InfeasibleError(f"no recovery to {goal}: {seen}")
        mv = seen[0]
        if mv.duration > 0:
            origin = START if k == 0 else "via"
            target = goal if k == len(moves) - 1 else "via"
            segs.append(
                Segment(
                    "move",
                    t,
                    mv.duration,
                    origin,
                    target,
                    f"recovery to {goal}",
                    mv.q_from,
                    mv.q_to,
                    mv,
                )
            )
            t += mv.duration
    if not segs:
        segs.append(Segment("dwell", 0.0, 0.0, goal, goal, f"at {goal}", qg, qg))
    return Plan(
        (),
        cell.name,
        law,
        tuple(segs),
        ((START, q0), (goal, qg)),
        t,
        slowdown,
        ("measured", "joints"),
    )


def plan_recovery(
    cell: Cell,
    q: ArrayLike,
    *,
    goal: str = "home",
    payload_kg: float = 0.0,
    near: tuple[str, ...] = (),
    law: Law | None = None,
    scale: float = RECOVERY_SCALE,
) -> Plan:
    """A verified move from the measured configuration ``q`` to station ``goal``, at rest.

    Args:
        cell: The cell.
        q: Where the arm is (4,) [rad] (measured by a driver).
        goal: The station to end at: "home", or a discard station while a cone is held.
        payload_kg: What the arm holds [kg] (the cone and its portions; 0 without a cone).
        near: Stations whose fixture allowance applies at the start (the arm stopped at or
            on the way to or from them): it may begin as close to their fixtures as they allow.
        law: Time law (default: the cell's :func:`~conebot.planning.planner.default_law`).
        scale: Fraction of the joints' velocity and acceleration limits to use, in (0, 1].

    Returns:
        The plan (``order`` empty, arrivals ``("recovery", q)`` then the goal), with its
        verification report.

    Raises:
        InputError: A malformed q, or an unknown goal.
        InfeasibleError: The arm is outside its joint limits, or no recovery verifies; the
            message names the link and the fixture in the way (or what else failed).

    Example:
        >>> from conebot.config import load_cell
        >>> cell = load_cell("compact")
        >>> q = 0.5 * (cell.station("cone").q + cell.station("vanilla").q)
        >>> plan_recovery(cell, q).verification.ok
        True
    """
    q0 = check_array(q, 4, "q").reshape(4).copy()
    st = cell.station(goal)
    lim = cell.arm.limits
    for j in range(4):
        if not lim.position_min[j] <= q0[j] <= lim.position_max[j]:
            lo, hi = math.degrees(lim.position_min[j]), math.degrees(lim.position_max[j])
            raise InfeasibleError(
                f"no recovery: joint {j + 1} is at {math.degrees(q0[j]):.3f}°, "
                f"outside its limits {lo:.3g}..{hi:.3g}°"
            )
    use_law: Law = law if law is not None else default_law(cell)
    slow = slower_cell(cell, scale)
    spec = Recovery(q0, st.name, float(payload_kg), tuple(near))
    why: list[str] = []
    options = sorted(st.options, key=lambda g: float(np.max(np.abs(g - q0))))
    for qg in options:
        if float(np.max(np.abs(qg - q0))) <= 1e-12:
            plan = _plan_of(slow, q0, st.name, qg, None, use_law)
            return replace(plan, verification=verify_plan(plan, cell, recovery=spec))
        for kind in ("best", "detour"):
            leg = (
                best_leg(slow, q0, qg, use_law)
                if kind == "best"
                else detour_leg(slow, q0, qg, use_law)
            )
            if not isinstance(leg, Leg):
                why.append(leg)
                continue
            plan = _plan_of(slow, q0, st.name, qg, leg, use_law)
            report = verify_plan(plan, cell, recovery=spec)
            for _ in range(RETIME_ROUNDS):
                scales = retime_scales(report.torque_slowdowns)
                if scales is None or not all(math.isfinite(k) for k in report.torque_slowdowns):
                    break
                plan = slowed_plan(plan, scales)
                report = verify_plan(plan, cell, recovery=spec)
            if report.ok:
                return replace(plan, verification=report)
            if report.contacts:
                _, _, shape, fixture, dist = min(report.contacts, key=lambda c: c[4])
                why.append(
                    f"{shape} would come {dist:.4g} m from {fixture} (clearance "
                    f"{cell.clearance_m:g} m)"
                )
            else:
                why.append("; ".join(report.failures))
    raise InfeasibleError(
        f"no verified recovery from q = {np.round(q0, 4).tolist()} rad to {st.name}: "
        + "; ".join(dict.fromkeys(why))
    )


def what_the_arm_holds(cell: Cell, plan: Plan, sigma: float) -> tuple[float, tuple[str, ...]]:
    """For a recovery from plan time ``sigma`` of ``plan``: the payload held then [kg] and the
    stations whose fixture allowance applies (the segment's origin and target, where they
    have one)."""
    from conebot.dynamics.payload import payload_schedule

    dyn = cell.arm.dynamics
    held = 0.0 if dyn is None else float(payload_schedule(plan, dyn.payload, [sigma])[0])
    seg = plan.segments[int(plan.segment_index(min(sigma, plan.cycle_time_s)))]
    near = tuple(
        n for n in (seg.origin, seg.target) if n in cell.stations and cell.stations[n].near
    )
    return held, near


def worst_case_hold(cell: Cell) -> tuple[float, tuple[str, ...]]:
    """For a recovery from an arm found away from home with nothing known of its cycle (at
    start-up): the heaviest cone an order can carry [kg], and every station with a fixture
    allowance (the arm may have stopped at any of them)."""
    dyn = cell.arm.dynamics
    worst = (
        0.0
        if dyn is None
        else dyn.payload.cone_mass
        + 3 * max((dyn.payload.portion(f) for f in cell.menu), default=0.0)
    )
    return worst, tuple(n for n, s in cell.stations.items() if s.near)
