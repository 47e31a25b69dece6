"""The crowd model: people who walk up to the cell, pause near a station and leave — and what
a sensor sees (the live feed of real people is :mod:`conebot.shop.people`).

Each person enters on a circle about the base (beyond the sensing range, or where nobody is
first seen inside S_p) or inside an entry zone, walks to a station at up to 1.6 m/s, approaches
at up to 2.0 m/s, pauses and leaves; every distribution is a field of :class:`PeopleModel`.
The monitor is given a measured track — delayed, noisy and inflated so that it always contains
the true person. The distributions in full: docs/collision.md, "The crowd model".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from conebot.model.cell import Cell, EntryZone
from conebot.model.shapes import MovingSphere


@dataclass(frozen=True, slots=True)
class PeopleModel:
    """Distributions of a scenario's people (ranges are uniform unless said otherwise)."""

    entry_margin_m: float = 1.5
    entry_angle_deg: float = 150.0
    lead_s: float = 5.0
    walk_speed_mps: tuple[float, float] = (1.0, 1.6)
    approach_speed_mps: tuple[float, float] = (1.6, 2.0)
    approach_m: float = 0.5
    stop_offset_m: tuple[float, float] = (0.3, 0.8)
    height_m: tuple[float, float] = (0.0, 0.3)
    pause_mean_s: float = 3.0
    pause_s: tuple[float, float] = (0.2, 15.0)
    radius_m: tuple[float, float] = (0.1, 0.2)
    latency_s: tuple[float, float] = (1 / 30, 0.1)
    noise_m: tuple[float, float] = (0.0, 0.03)
    zone_share: float = 0.5


@dataclass(frozen=True, slots=True)
class Person:
    """One drawn person: the true track, and the measured (delayed, noisy, inflated) one.

    Attributes:
        true: Where the person is (waypoints, linear in between).
        measured: What the monitor is given.
        latency_s: The sensor's latency for this person [s].
        noise_m: Bound on the position error of the measured waypoints [m].
        station: The station the person walks to.
    """

    true: MovingSphere
    measured: MovingSphere
    latency_s: float
    noise_m: float
    station: str


def _u(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def _edge_point(rng: np.random.Generator, radius: float, half_angle: float, z: float) -> np.ndarray:
    a = rng.uniform(-half_angle, half_angle)
    return np.array([radius * math.cos(a), radius * math.sin(a), z])


def entry_radius(
    cell: Cell,
    model: PeopleModel | None = None,
    sp_max_m: float = 0.0,
    tick_approach_m: float = 0.0,
) -> float:
    """Radius of the entry circle [m]: reach + max(``entry_margin_m``, S_p,max + slack).

    The slack is the largest link or cone radius, the largest person radius, the largest
    inflation of the measured sphere (approach speed × latency + noise) and one tick of
    approach (``tick_approach_m``), so a person on the circle is at least S_p,max from any
    point of the arm as the monitor measures it.

    Args:
        cell: The cell (arm lengths, link radii).
        model: The people distributions.
        sp_max_m: The largest protective distance of the cycle [m].
        tick_approach_m: (v_h + v_bound)·tick [m].
    """
    m = model if model is not None else PeopleModel()
    arm, g = cell.arm, cell.geometry
    reach = arm.a2 + arm.a3 + arm.a4
    slack = (
        max(*g.link_radius, g.cone_radius)
        + m.radius_m[1]
        + m.noise_m[1]
        + m.approach_speed_mps[1] * m.latency_s[1]
        + tick_approach_m
    )
    return reach + max(m.entry_margin_m, sp_max_m + slack)


def draw_person(
    rng: np.random.Generator,
    cell: Cell,
    cycle_s: float,
    name: str,
    model: PeopleModel | None = None,
    ring_m: float | None = None,
    zones: tuple[EntryZone, ...] = (),
) -> Person:
    """One person of a scenario (see the module docstring for every distribution).

    Args:
        rng: The scenario's generator (the draws consume it in a fixed order).
        cell: The cell (its stations and the arm's reach).
        cycle_s: The planned cycle time [s] (entries are spread over it).
        name: The person's name in reports.
        model: The distributions (default :class:`PeopleModel`).
        ring_m: Radius of the entry circle [m] (default: :func:`entry_radius` of the cell).
        zones: Entry zones: a share ``zone_share`` of people first appear inside one (drawn
            after every other draw, so a cell without zones draws as before).
    """
    m = model if model is not None else PeopleModel()
    ring = ring_m if ring_m is not None else entry_radius(cell, m)
    half = math.radians(m.entry_angle_deg)
    names = [s for s in cell.stations if s != "home"]
    station = names[int(rng.integers(len(names)))]
    tcp = cell.station_tcp(station)
    z = float(tcp[2]) + _u(rng, m.height_m)
    horizontal = np.array([tcp[0], tcp[1]])
    norm = float(np.linalg.norm(horizontal))
    out = horizontal / norm if norm > 1e-9 else np.array([1.0, 0.0])
    stop = np.array([*(horizontal + _u(rng, m.stop_offset_m) * out), z])
    start = _edge_point(rng, ring, half, z)
    exit_ = _edge_point(rng, ring, half, z)
    v_walk, v_near = _u(rng, m.walk_speed_mps), _u(rng, m.approach_speed_mps)
    pause = float(np.clip(rng.exponential(m.pause_mean_s), *m.pause_s))
    t0 = float(rng.uniform(-m.lead_s, cycle_s))
    radius = _u(rng, m.radius_m)
    latency, noise = _u(rng, m.latency_s), _u(rng, m.noise_m)
    if zones and rng.uniform() < m.zone_share:  # appears in a zone (a door): body inside it
        zone = zones[int(rng.integers(len(zones)))]
        box_half = np.maximum(np.array(zone.size) / 2 - radius, 0.0)
        start = np.array(zone.center) + rng.uniform(-1.0, 1.0, 3) * box_half
    # the true track: entry → approach start → stop (pause) → exit
    L = float(np.linalg.norm(stop - start))
    near = min(m.approach_m, L)
    mid = stop + (start - stop) * (near / L) if L > 0 else stop.copy()
    pts = [start, mid, stop, stop, exit_]
    t1 = t0 + (L - near) / v_walk
    t2 = t1 + near / v_near
    t3 = t2 + pause
    t4 = t3 + float(np.linalg.norm(exit_ - stop)) / v_walk
    times = np.array([t0, t1, t2, t3, t4])
    keep = np.concatenate([[True], np.diff(times) > 1e-9])  # drop a zero-length leg
    times, P = times[keep], np.array(pts)[keep]
    true = MovingSphere(name, radius, times, P)
    # the measured track: delayed, an error in a ball of radius `noise` at every waypoint
    d = rng.normal(size=(len(times), 3))
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    err = d * noise * rng.uniform(size=(len(times), 1)) ** (1 / 3)
    mt = np.concatenate([[times[0]], times + latency])
    mp = np.vstack([P[:1] + err[:1], P + err])
    inflate = true.max_speed * latency + noise  # |true − measured centre| never exceeds it
    measured = MovingSphere(name, radius + inflate, mt, mp)
    return Person(true, measured, latency, noise, station)


def draw_people(
    rng: np.random.Generator,
    cell: Cell,
    cycle_s: float,
    k: int,
    model: PeopleModel | None = None,
    ring_m: float | None = None,
    zones: tuple[EntryZone, ...] = (),
) -> list[Person]:
    """``k`` people for one scenario, ``person1`` … ``personK`` (see :func:`draw_person`)."""
    return [
        draw_person(rng, cell, cycle_s, f"person{i + 1}", model, ring_m, zones) for i in range(k)
    ]
