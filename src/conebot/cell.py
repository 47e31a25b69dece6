"""The work cell: stations, menu, dwell times, limits; loaded from TOML (two cells shipped).

A cell file::

    [cell]
    name = "default"
    max_cycle_s = 60.0              # a whole order cycle must fit in this
    singularity_margin_m = 0.05     # required along every move (metres, see singularity.py)
    cone_accel_max_mps2 = 2.5       # optional: TCP acceleration bound so the swirl stays on

    [arm]                           # as in an arm file (see conebot.arm.load_arm)
    ...

    [menu]
    flavors = ["vanilla", "chocolate", "mango"]   # each needs a station of the same name

    [stations.home]                 # required: home, cone, customer, and one per flavor
    q_deg = [0, 0, 0]               # joints q1..q3 (q_rad also accepted); q4 keeps the cone level
    dwell_s = 0.0

    [stations.vanilla]
    position_m = [0.32, 0.18, 0.30] # or a TCP position, solved by closed-form IK
    branch = "front-elbow-up"       # optional preferred IK branch
    dwell_s = 4.0

Names are case-insensitive and stored in lower case. Every error names the file, the field,
the bad value and what is allowed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.arm import Arm, arm_from_mapping, read_toml, reject_unknown
from conebot.collision import Box, Plane
from conebot.errors import ConfigError, OrderError, UnreachableError
from conebot.ik import BRANCHES, ik
from conebot.kinematics import level_configuration
from conebot.singularity import singularity_margin

ROLES = ("home", "cone", "customer")
"""Stations every cell must have, besides one per menu flavor."""
SHIPPED = ("default", "compact")
MAX_FLAVORS = 3
DEFAULT_MAX_CYCLE_S = 60.0
DEFAULT_MARGIN_M = 0.05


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
    """

    name: str
    options: FloatArray
    branches: tuple[str, ...]
    position: FloatArray | None
    dwell_s: float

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
        tick_s: Monitor period [s].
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

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"ssm.{name} = {v} is invalid; allowed: finite and ≥ 0")
        if self.braking_factor <= 1.0:
            raise ConfigError(
                f"ssm.braking_factor = {self.braking_factor} must be > 1 (braking beyond the "
                "planned acceleration is what lets the arm slow a planned move)"
            )
        if self.tick_s <= 0:
            raise ConfigError(f"ssm.tick_s = {self.tick_s} must be > 0")


def ssm_from_mapping(table: Mapping[str, Any], where: str) -> SsmParams:
    """Read an ``[ssm]`` table (field names as in :class:`SsmParams`)."""
    fields = set(SsmParams.__dataclass_fields__)
    reject_unknown(table, sorted(fields), where)
    kw = {}
    for k, v in table.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"{where}.{k} = {v!r} is not a number")
        kw[k] = float(v)
    try:
        return SsmParams(**kw)
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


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

    def station(self, name: str) -> Station:
        """The station called ``name`` (case-insensitive)."""
        key = name.lower()
        if key not in self.stations:
            raise ConfigError(
                f"{self.source}: no station {name!r}; stations: {', '.join(self.stations)}"
            )
        return self.stations[key]


def parse_order(cell: Cell, flavors: Sequence[str], where: str = "order") -> tuple[str, ...]:
    """Validate an order: 1–3 flavors from the cell's menu, case-insensitive, repeats allowed.

    Raises:
        OrderError: Naming the bad flavor and listing the menu, or the bad count.

    Example:
        >>> parse_order(default_cell(), ["Vanilla", "MANGO"])
        ('vanilla', 'mango')
    """
    names = [str(f).strip().lower() for f in flavors]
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


# ---------------------------------------------------------------------------------------------
# loading


def _num(value: Any, where: str, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} = {value!r} is not a number; allowed: {allowed}")
    return float(value)


def _vec(value: Any, n: int, where: str, allowed: str) -> FloatArray:
    if not isinstance(value, list) or len(value) != n:
        raise ConfigError(f"{where} = {value!r} is invalid; allowed: {allowed}")
    out: FloatArray = np.array([_num(v, where, allowed) for v in value], dtype=np.float64)
    if not np.all(np.isfinite(out)):
        raise ConfigError(f"{where} = {value!r} must be finite; allowed: {allowed}")
    return out


_STATION_FIELDS = ("q_deg", "q_rad", "position_m", "branch", "dwell_s")
_CELL_FIELDS = ("name", "max_cycle_s", "singularity_margin_m", "cone_accel_max_mps2")


def _station(arm: Arm, name: str, table: Any, where: str, margin_m: float) -> Station:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table, got {table!r}")
    reject_unknown(table, _STATION_FIELDS, where)
    given = [k for k in ("q_deg", "q_rad", "position_m") if k in table]
    if len(given) != 1:
        raise ConfigError(
            f"{where}: give exactly one of q_deg, q_rad (joints q1..q3) or position_m "
            f"(TCP x, y, z), got {given or 'none'}"
        )
    dwell = _num(table.get("dwell_s", 0.0), f"{where}.dwell_s", "finite and ≥ 0 [s]")
    if not (math.isfinite(dwell) and dwell >= 0):
        raise ConfigError(f"{where}.dwell_s = {dwell} is invalid; allowed: finite and ≥ 0 [s]")
    lim = arm.limits
    if given[0] in ("q_deg", "q_rad"):
        if "branch" in table:
            raise ConfigError(f"{where}.branch only applies to position_m stations")
        key = given[0]
        q3 = _vec(table[key], 3, f"{where}.{key}", "3 numbers: q1, q2, q3")
        q = level_configuration(arm, np.radians(q3) if key == "q_deg" else q3)
        for j in range(4):
            if not lim.position_min[j] <= q[j] <= lim.position_max[j]:
                unit = math.degrees if key == "q_deg" else float
                raise ConfigError(
                    f"{where}.{key}: joint {j + 1} = {unit(q[j]):.6g} "
                    f"{'deg' if key == 'q_deg' else 'rad'}"
                    + (" (q4 from the level cone)" if j == 3 else "")
                    + f" is outside its limits [{unit(lim.position_min[j]):.6g}, "
                    f"{unit(lim.position_max[j]):.6g}]"
                )
        m = float(singularity_margin(arm, q[:3]))
        if m < margin_m:
            raise ConfigError(
                f"{where}.{key}: singularity margin {m:.4g} m is below the cell's "
                f"singularity_margin_m = {margin_m:g} m"
            )
        return Station(name, q[None, :], ("joints",), None, dwell)
    p = _vec(table["position_m"], 3, f"{where}.position_m", "3 numbers: x, y, z [m]")
    try:
        sols = ik(arm, p)
    except UnreachableError as exc:
        raise ConfigError(f"{where}.position_m = {p.tolist()} is unreachable: {exc}") from None
    branch = table.get("branch")
    if branch is not None and branch not in BRANCHES:
        raise ConfigError(f"{where}.branch = {branch!r}; allowed: {', '.join(BRANCHES)}")
    ok = []
    reasons = []
    for s in sols:
        m = float(singularity_margin(arm, s.q[:3]))
        if not s.within_limits:
            reasons.append(f"{s.branch}: outside the joint limits")
        elif m < margin_m:
            reasons.append(f"{s.branch}: singularity margin {m:.4g} m < {margin_m:g} m")
        else:
            ok.append(s)
    if branch is not None:
        ok = [s for s in ok if s.branch == branch] or []
        if not ok:
            raise ConfigError(
                f"{where}.branch = {branch!r} is not usable at {p.tolist()}: "
                + ("; ".join(r for r in reasons if r.startswith(branch)) or "no such IK solution")
            )
    if not ok:
        raise ConfigError(
            f"{where}.position_m = {p.tolist()}: no IK branch is usable ({'; '.join(reasons)})"
        )
    Q = np.array([s.q for s in ok])
    return Station(name, Q, tuple(s.branch for s in ok), p, dwell)


def cell_from_mapping(data: Mapping[str, Any], source: str = "cell") -> Cell:
    """Build and validate a :class:`Cell` from a parsed TOML document."""
    top_unknown = sorted(set(data) - {"cell", "arm", "menu", "stations", "geometry", "ssm"})
    if top_unknown:
        raise ConfigError(
            f"{source}: unknown table(s) {', '.join(top_unknown)}; "
            "allowed: cell, arm, menu, stations, geometry, ssm"
        )
    for key in ("cell", "arm", "menu", "stations"):
        if key not in data:
            raise ConfigError(f"{source}: missing [{key}] table")
    c = data["cell"]
    reject_unknown(c, _CELL_FIELDS, f"{source}: cell")
    max_cycle = _num(
        c.get("max_cycle_s", DEFAULT_MAX_CYCLE_S), f"{source}: cell.max_cycle_s", "> 0 [s]"
    )
    if not (math.isfinite(max_cycle) and max_cycle > 0):
        raise ConfigError(f"{source}: cell.max_cycle_s = {max_cycle} is invalid; allowed: > 0 [s]")
    margin = _num(
        c.get("singularity_margin_m", DEFAULT_MARGIN_M),
        f"{source}: cell.singularity_margin_m",
        "≥ 0 [m]",
    )
    if not (math.isfinite(margin) and margin >= 0):
        raise ConfigError(
            f"{source}: cell.singularity_margin_m = {margin} is invalid; allowed: ≥ 0 [m]"
        )
    cone = c.get("cone_accel_max_mps2")
    if cone is not None:
        cone = _num(cone, f"{source}: cell.cone_accel_max_mps2", "> 0 [m/s²]")
        if not (math.isfinite(cone) and cone > 0):
            raise ConfigError(
                f"{source}: cell.cone_accel_max_mps2 = {cone} is invalid; allowed: > 0 [m/s²]"
            )
    arm = arm_from_mapping(data["arm"], where=f"{source}: arm")
    menu_t = data["menu"]
    flavors = menu_t.get("flavors") if isinstance(menu_t, Mapping) else None
    if not isinstance(flavors, list) or not flavors or not all(isinstance(f, str) for f in flavors):
        raise ConfigError(
            f"{source}: menu.flavors = {flavors!r}; allowed: a non-empty list of names"
        )
    menu = tuple(f.strip().lower() for f in flavors)
    dup = sorted({f for f in menu if menu.count(f) > 1})
    if dup:
        raise ConfigError(f"{source}: menu.flavors lists {', '.join(dup)} more than once")
    clash = sorted(set(menu) & set(ROLES))
    if clash:
        raise ConfigError(
            f"{source}: menu.flavors may not use the station roles {', '.join(clash)}"
        )
    st = data["stations"]
    if not isinstance(st, Mapping):
        raise ConfigError(f"{source}: stations must be a table of tables")
    lowered: dict[str, str] = {}
    for raw in st:
        key = raw.strip().lower()
        if key in lowered:
            raise ConfigError(
                f"{source}: duplicate station names {lowered[key]!r} and {raw!r} (names are "
                "case-insensitive)"
            )
        lowered[key] = raw
    for need in (*ROLES, *menu):
        if need not in lowered:
            what = "menu flavor" if need in menu else "station"
            raise ConfigError(
                f"{source}: {what} {need!r} has no [stations.{need}] table; stations given: "
                f"{', '.join(lowered) or 'none'}"
            )
    stations = {
        key: _station(arm, key, st[raw], f"{source}: stations.{raw}", margin)
        for key, raw in lowered.items()
    }
    name = c.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ConfigError(f"{source}: cell.name = {name!r} must be a string")
    geometry = _geometry(data.get("geometry", {}), f"{source}: geometry")
    ssm_t = data.get("ssm", {})
    if not isinstance(ssm_t, Mapping):
        raise ConfigError(f"{source}: ssm must be a table")
    ssm = ssm_from_mapping(ssm_t, f"{source}: ssm")
    return Cell(name, arm, stations, menu, max_cycle, margin, cone, source, geometry, ssm)


_GEOMETRY_FIELDS = ("link_radius_m", "cone_radius_m", "floor_z_m", "box")
_BOX_FIELDS = ("name", "center_m", "size_m", "rpy_deg")


def _geometry(table: Any, where: str) -> Geometry:
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table")
    reject_unknown(table, _GEOMETRY_FIELDS, where)
    radii = table.get("link_radius_m", [DEFAULT_LINK_RADIUS_M] * 4)
    if not isinstance(radii, list):
        radii = [radii] * 4
    lr = _vec(radii, 4, f"{where}.link_radius_m", "4 radii ≥ 0 [m], links 1..4")
    if np.any(lr < 0):
        raise ConfigError(f"{where}.link_radius_m = {radii} is invalid; allowed: radii ≥ 0 [m]")
    cone = _num(
        table.get("cone_radius_m", DEFAULT_CONE_RADIUS_M), f"{where}.cone_radius_m", "≥ 0 [m]"
    )
    if not (math.isfinite(cone) and cone >= 0):
        raise ConfigError(f"{where}.cone_radius_m = {cone} is invalid; allowed: ≥ 0 [m]")
    floor = None
    if "floor_z_m" in table:
        z0 = _num(table["floor_z_m"], f"{where}.floor_z_m", "a height [m]")
        if not math.isfinite(z0):
            raise ConfigError(f"{where}.floor_z_m = {z0} must be finite")
        floor = Plane("floor", np.array([0.0, 0.0, 1.0]), z0)
    boxes = []
    raw_boxes = table.get("box", [])
    if not isinstance(raw_boxes, list):
        raise ConfigError(f"{where}.box must be an array of tables ([[geometry.box]])")
    for k, b in enumerate(raw_boxes):
        w = f"{where}.box[{k}]"
        if not isinstance(b, Mapping):
            raise ConfigError(f"{w} must be a table")
        reject_unknown(b, _BOX_FIELDS, w)
        name = b.get("name", f"box{k}")
        center = _vec(b.get("center_m"), 3, f"{w}.center_m", "x, y, z [m]")
        size = _vec(b.get("size_m"), 3, f"{w}.size_m", "edge lengths > 0 [m]")
        if np.any(size <= 0):
            raise ConfigError(
                f"{w}.size_m = {size.tolist()} is invalid; allowed: edge lengths > 0 [m]"
            )
        rpy = np.radians(
            _vec(b.get("rpy_deg", [0, 0, 0]), 3, f"{w}.rpy_deg", "roll, pitch, yaw [deg]")
        )
        cr, sr, cp, sp, cy, sy = (
            np.cos(rpy[0]),
            np.sin(rpy[0]),
            np.cos(rpy[1]),
            np.sin(rpy[1]),
            np.cos(rpy[2]),
            np.sin(rpy[2]),
        )
        R = np.array(
            [
                [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                [-sp, cp * sr, cp * cr],
            ]
        )  # Rz(yaw)·Ry(pitch)·Rx(roll)
        boxes.append(Box(str(name), center, size / 2, R))
    return Geometry(tuple(float(x) for x in lr), cone, tuple(boxes), floor)  # type: ignore[arg-type]


def load_cell(path_or_name: str | Path) -> Cell:
    """Load a cell from a TOML file, or a shipped cell by name (``"default"``, ``"compact"``).

    Example:
        >>> load_cell("compact").menu
        ('vanilla', 'chocolate', 'mango')
    """
    key = str(path_or_name)
    if key in SHIPPED and not Path(key).exists():
        text = resources.files("conebot.data").joinpath(f"{key}.toml").read_text("utf-8")
        import tomllib

        return cell_from_mapping(tomllib.loads(text), source=f"{key} (shipped)")
    data = read_toml(path_or_name)
    return cell_from_mapping(data, source=key)


def default_cell() -> Cell:
    """The paper's Figure 9 cell (see ``data/default.toml``)."""
    return load_cell("default")
