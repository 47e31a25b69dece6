"""The work cell as data: stations, menu, dwell times, limits, geometry, SSM parameters.

Cells are read from TOML by :mod:`conebot.config` (two are shipped: ``default``, the paper's
Figure 9, and ``compact``, a counter-top cell). Names are case-insensitive and stored in
lower case.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConfigError, OrderError
from conebot.model.arm import Arm
from conebot.model.kinematics import fk, tcp_position
from conebot.model.shapes import Box, Plane

ROLES = ("home", "cone", "customer")
"""Stations every cell must have, besides one per menu flavor."""
MAX_FLAVORS = 3
"""The most flavors one order may have (the paper's cone holds three)."""
DEFAULT_MAX_CYCLE_S = 60.0
DEFAULT_MARGIN_M = 0.05
DEFAULT_CLEARANCE_M = 0.01
"""Default smallest link/cone–fixture distance [m]: 1 cm, above the arm's repeatability
(typically 0.1 mm) and a cone's wobble, small enough for a counter-top cell."""


@dataclass(frozen=True, slots=True)
class Station:
    """A place the arm visits, with its candidate configurations.

    Attributes:
        name: Lower-case name.
        options: Candidate level configurations (k, 4) [rad]: one for a joint-space station,
            every IK branch within limits and the margin for a position station.
        branches: Branch name of each option ("joints" for a joint-space station).
        position: The TCP target (3,) [m] for a position station, else None.
        dwell_s: Time spent at the station [s].
        near: Fixtures the arm may come closer to than the cell's ``clearance_m`` at this
            station (a nozzle's dispenser over the cone): while it rests here and on the moves
            in and out, down to ``near_clearance_m``, never into them.
        near_clearance_m: The clearance to the ``near`` fixtures there [m], ≥ 0.
    """

    name: str
    options: FloatArray
    branches: tuple[str, ...]
    position: FloatArray | None
    dwell_s: float
    near: tuple[str, ...] = ()
    near_clearance_m: float = 0.0

    @property
    def q(self) -> FloatArray:
        """The first (preferred) configuration (4,) [rad]."""
        q: FloatArray = self.options[0]
        return q


DEFAULT_LINK_RADIUS_M = 0.05
DEFAULT_CONE_RADIUS_M = 0.06


@dataclass(frozen=True, slots=True)
class Geometry:
    """Collision geometry of the arm and the cell.

    Attributes:
        link_radius: Capsule radius of links 1..4 [m] (link i joins frame origins i−1 and i).
        cone_radius: Radius of the sphere around the cone at the TCP [m].
        boxes: Static boxes (counter top, dispenser bodies, walls).
        floor: The floor or table plane, or None. Link 1 stands on it and is not checked.
    """

    link_radius: tuple[float, float, float, float] = (DEFAULT_LINK_RADIUS_M,) * 4
    cone_radius: float = DEFAULT_CONE_RADIUS_M
    boxes: tuple[Box, ...] = ()
    floor: Plane | None = None


@dataclass(frozen=True, slots=True)
class EntryZone:
    """A box in which a person can first appear (axis-aligned; hashable, so the SSM
    parameters that hold it can key caches).

    Attributes:
        name: Its name in reports.
        center: Centre (x, y, z) [m].
        size: Edge lengths (x, y, z) [m], each > 0.
    """

    name: str
    center: tuple[float, float, float]
    size: tuple[float, float, float]

    def box(self) -> Box:
        """The zone as a :class:`~conebot.model.shapes.Box` (for the distance routines)."""
        return Box(self.name, np.array(self.center), np.array(self.size) / 2, np.eye(3))


@dataclass(frozen=True, slots=True)
class SsmParams:
    """Speed-and-separation parameters (ISO/TS 15066 terms), SI units.

    Attributes:
        human_speed_mps: v_h far from the arm [m/s] (ISO 13855: 1.6).
        human_speed_near_mps: v_h within ``near_distance_m`` [m/s] (2.0).
        near_distance_m: Where the near speed applies [m] (0.5).
        reaction_time_s: T_r, sensing plus controller reaction [s].
        intrusion_m: C, intrusion distance [m] (0 for a tracked, inflated sphere).
        sensor_uncertainty_m: Z_d [m].
        robot_uncertainty_m: Z_r [m].
        braking_factor: Braking may use this multiple of the planned joint accelerations.
        tick_s: Monitor period [s], 1 ms to 100 ms.
        speed_uncertainty_mps: Added to a track's own measured speed [m/s]; v_h is the larger
            of the model's speed and the track's (ISO/TS 15066 allows the measured speed).
        max_wait_s: Longest the monitor delays a cycle [s]; a person who keeps the arm
            stopped longer blocks the cycle (reported, never waited out).
        sensor_period_s: Period of the people sensor (a vision system's tracker) [s]
            (1/30: 30 Hz).
        stale_periods: A live monitor whose newest people data is older than this many
            sensor periods stops the arm (the data is stale); see :attr:`stale_after_s`.
        sensing_range_m: How far from the arm the people tracker sees [m]: every person whose
            separation from the arm (the monitor's distance) is at most this is in its data,
            so a person is first seen no nearer than this (walking in from outside). Every
            plan keeps its protective distance within it while the arm moves
            (:mod:`conebot.planning.sensing`); inf: not stated (nothing is slowed, and the
            verifier still reports the range each plan needs).
        entry_zones: Places inside the range where a person can first appear (a door, the
            end of a counter): a person's whole body is inside one of these boxes when first
            seen there, so every plan also keeps its protective distance within each zone's
            distance from the arm.
    """

    human_speed_mps: float = 1.6
    human_speed_near_mps: float = 2.0
    near_distance_m: float = 0.5
    reaction_time_s: float = 0.1
    intrusion_m: float = 0.0
    sensor_uncertainty_m: float = 0.05
    robot_uncertainty_m: float = 0.02
    braking_factor: float = 2.0
    tick_s: float = 0.005
    speed_uncertainty_mps: float = 0.0
    max_wait_s: float = 60.0
    sensor_period_s: float = 1.0 / 30.0
    stale_periods: float = 3.0
    sensing_range_m: float = math.inf
    entry_zones: tuple[EntryZone, ...] = ()

    @property
    def stale_after_s(self) -> float:
        """Age of the newest people data beyond which it is stale [s]: period × N."""
        return self.sensor_period_s * self.stale_periods

    def __post_init__(self) -> None:
        for name, (lo, hi) in SSM_RANGES.items():
            v = getattr(self, name)
            if name == "sensing_range_m" and v == math.inf:
                continue  # not stated
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ConfigError.invalid(name, v, f"{lo:g}..{hi:g}", "ssm")
        if self.braking_factor <= 1.0:
            raise ConfigError.invalid(
                "braking_factor",
                self.braking_factor,
                "> 1 (braking beyond the planned "
                "acceleration is what lets the arm slow a planned move)",
                "ssm",
            )


SSM_RANGES: dict[str, tuple[float, float]] = {
    "human_speed_mps": (0.0, 20.0),
    "human_speed_near_mps": (0.0, 20.0),
    "near_distance_m": (0.0, 100.0),
    "reaction_time_s": (0.0, 10.0),
    "intrusion_m": (0.0, 10.0),
    "sensor_uncertainty_m": (0.0, 10.0),
    "robot_uncertainty_m": (0.0, 10.0),
    "braking_factor": (1.0, 100.0),
    "tick_s": (1e-3, 0.1),
    "speed_uncertainty_mps": (0.0, 20.0),
    "max_wait_s": (0.0, 3600.0),
    "sensor_period_s": (1e-3, 1.0),
    "stale_periods": (1.0, 100.0),
    "sensing_range_m": (0.01, 1000.0),
}
"""Allowed range of each numeric :class:`SsmParams` field (its unit is in its name);
``sensing_range_m`` may also be inf (not stated)."""


DXL_MODELS = ("XM430-W210", "XM430-W350", "XM540-W150", "XM540-W270")
"""Dynamixel models a ``[driver]`` table may name (their control tables are in
:mod:`conebot.robot.dynamixel`)."""


@dataclass(frozen=True, slots=True)
class DriverParams:
    """How the arm is driven: control rate, watchdog, tolerances, motor calibration.

    The ideal and MuJoCo drivers use the rate, the watchdog and the tolerances; the Dynamixel
    driver also the bus and the per-joint calibration, where a servo's position in ticks is
    ``2048 + direction·gear·(q − zero_offset)·4096/2π`` (4096 ticks a motor turn, 2048 the
    middle of the range).

    Attributes:
        rate_hz: Control rate: one read and one command per cycle [Hz], 10..1000.
        watchdog_s: The arm holds by itself after this long without a command [s]
            (Dynamixel's bus watchdog counts 20 ms units: 0.02..2.54).
        tracking_tolerance: Largest |q_measured − q_commanded| per joint while moving (4,)
            [rad]; beyond it the loop makes a protective stop.
        station_tolerance: A measured configuration within this of a station (every joint)
            counts as being at it [rad]; elsewhere the arm needs a recovery move.
        lost_frames_max: Consecutive lost feedback frames tolerated before a protective stop.
        baud: Serial bus speed [bit/s] (Dynamixel).
        ids: Servo id per joint (Dynamixel), or () when the cell names no servos.
        models: Dynamixel model per joint (one of :data:`DXL_MODELS`).
        zero_offset: Joint angle at the servo's middle tick, per joint (4,) [rad].
        direction: +1 or −1 per joint: the servo's positive sense against the joint's.
        gear: Motor turns per joint turn (4,) (1 for a servo on the joint).
    """

    rate_hz: float = 100.0
    watchdog_s: float = 0.1
    tracking_tolerance: tuple[float, ...] = (math.radians(5.0),) * 4
    station_tolerance: float = math.radians(0.5)
    lost_frames_max: int = 3
    baud: int = 1_000_000
    ids: tuple[int, ...] = ()
    models: tuple[str, ...] = ()
    zero_offset: tuple[float, ...] = (0.0,) * 4
    direction: tuple[int, ...] = (1,) * 4
    gear: tuple[float, ...] = (1.0,) * 4


@dataclass(frozen=True, slots=True)
class Cell:
    """A complete work cell.

    Attributes:
        name: Cell name.
        arm: The arm, with its limits.
        stations: All stations, keyed by lower-case name.
        menu: Flavor names in menu order.
        max_cycle_s: Longest allowed cycle [s].
        singularity_margin_m: Margin required along every move [m].
        cone_accel_max_mps2: TCP acceleration bound [m/s²], or None.
        source: Where the cell came from (file or shipped name).
        geometry: Link and cone radii, the fixtures (boxes, floor).
        ssm: Speed-and-separation parameters.
        clearance_m: Smallest distance allowed between any link or the cone and any fixture,
            at every instant of the cycle [m] (stations may allow less for named fixtures).
        driver: How the arm is driven (``[driver]``).
    """

    name: str
    arm: Arm
    stations: Mapping[str, Station]
    menu: tuple[str, ...]
    max_cycle_s: float = DEFAULT_MAX_CYCLE_S
    singularity_margin_m: float = DEFAULT_MARGIN_M
    cone_accel_max_mps2: float | None = None
    source: str = field(default="Cell", compare=False)
    geometry: Geometry = field(default_factory=Geometry)
    ssm: SsmParams = field(default_factory=lambda: SsmParams())
    clearance_m: float = DEFAULT_CLEARANCE_M
    driver: DriverParams = field(default_factory=lambda: DriverParams())

    def station(self, name: str) -> Station:
        """The station called ``name`` (case-insensitive)."""
        key = name.lower()
        if key not in self.stations:
            raise ConfigError(
                f"{self.source}: no station {name!r}; stations: {', '.join(self.stations)}"
            )
        return self.stations[key]

    def station_tcp(self, name: str) -> FloatArray:
        """Where the TCP is at a station (3,) [m]: its target, or FK of its configuration."""
        st = self.station(name)
        if st.position is not None:
            return st.position
        return tcp_position(self.arm, st.q)


def parse_order(cell: Cell, flavors: Sequence[str], where: str = "order") -> tuple[str, ...]:
    """Validate an order: 1–3 flavors from the cell's menu, case-insensitive, repeats allowed.

    Raises:
        OrderError: Naming the bad flavor and listing the menu, or the bad count.

    Example:
        >>> from conebot.config import default_cell
        >>> parse_order(default_cell(), ["Vanilla", "MANGO"])
        ('vanilla', 'mango')
    """
    names = [" ".join(str(f).split()).lower() for f in flavors]
    if not 1 <= len(names) <= MAX_FLAVORS:
        raise OrderError(
            f"{where}: an order has 1 to {MAX_FLAVORS} flavors, got {len(names)}"
            + (f" ({', '.join(flavors)})" if flavors else "")
            + f"; menu: {', '.join(cell.menu)}"
        )
    for raw, name in zip(flavors, names, strict=True):
        if name not in cell.menu:
            raise OrderError(f"{where}: unknown flavor {raw!r}; menu: {', '.join(cell.menu)}")
    return tuple(names)


def stations_at(cell: Cell, q: FloatArray, tol: float) -> list[tuple[str, ...]]:
    """Per configuration of q (n, 4) [rad] the stations it is at, in the cell's order: within
    ``tol`` [rad] of one of a station's joint options, or its TCP (by FK) within ``tol`` [m] of
    the station's position."""
    q = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    tcp = fk(cell.arm, q)[:, :3, 3] if q.size else np.zeros((0, 3))
    hits = []
    for st in cell.stations.values():
        opts = np.asarray(st.options, dtype=np.float64).reshape(-1, 4)
        at = np.any(np.max(np.abs(q[:, None, :] - opts[None]), axis=2) <= tol, axis=1)
        if st.position is not None:
            at |= np.linalg.norm(tcp - st.position, axis=1) <= tol
        hits.append(at)
    names = list(cell.stations)
    return [
        tuple(n for n, h in zip(names, row, strict=True) if h)
        for row in (np.array(hits).T if hits else np.zeros((len(q), 0), dtype=bool))
    ]
