"""Cell documents: ``[cell]``, ``[menu]``, ``[stations.*]``, ``[geometry]``, ``[ssm]``,
``[driver]``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from conebot._validate import FloatArray, reject_unknown, toml_number, toml_table, toml_vector
from conebot.collision.pairs import SHAPES as _SHAPES
from conebot.collision.pairs import static_clearances
from conebot.config.arm_file import arm_from_mapping
from conebot.config.driver import driver_from_mapping
from conebot.config.inertia_file import check_portions, hold_station
from conebot.errors import ConfigError, UnreachableError
from conebot.ik.closed_form import BRANCHES, ik
from conebot.model.arm import Arm
from conebot.model.cell import (
    DEFAULT_CLEARANCE_M,
    DEFAULT_CONE_RADIUS_M,
    DEFAULT_LINK_RADIUS_M,
    DEFAULT_MARGIN_M,
    DEFAULT_MAX_CYCLE_S,
    ROLES,
    SSM_RANGES,
    Cell,
    EntryZone,
    Geometry,
    SsmParams,
    Station,
)
from conebot.model.kinematics import level_configuration
from conebot.model.shapes import Box, Plane
from conebot.model.singularity import singularity_margin

_TOP_TABLES = ("cell", "arm", "menu", "stations", "geometry", "ssm", "driver")
_CELL_FIELDS = ("name", "max_cycle_s", "singularity_margin_m", "cone_accel_max_mps2",
                "clearance_m")  # fmt: skip
_STATION_FIELDS = ("q_deg", "q_rad", "position_m", "branch", "dwell_s", "near",
                   "near_clearance_m")  # fmt: skip
MAX_CLEARANCE_M = 1.0
MAX_RADIUS_M = 1.0
MAX_EXTENT_M = 100.0
MAX_DWELL_S = 3600.0
MAX_CYCLE_S = 86_400.0
CONE_ACCEL_RANGE = (1e-3, 1e3)
"""Ranges of cell fields: a day's cycle at most, an hour's dwell, fixtures within 100 m."""
_GEOMETRY_FIELDS = ("link_radius_m", "cone_radius_m", "floor_z_m", "box")
_BOX_FIELDS = ("name", "center_m", "size_m", "rpy_deg")


def _checked(table: Mapping[str, Any], key: str, where: str, allowed: str, default: float,
             ok: Any) -> float:  # fmt: skip
    """A number field that must satisfy ``ok(value)``; the message shows it as written."""
    v = toml_number(table, key, where, allowed, default)
    if not ok(v):
        raise ConfigError.invalid(key, table[key], allowed, where)
    return v


def ssm_from_mapping(table: Mapping[str, Any], where: str) -> SsmParams:
    """Read an ``[ssm]`` table (field names as in :class:`~conebot.model.cell.SsmParams`;
    ``[[ssm.entry_zone]]`` tables with ``name``, ``center_m`` and ``size_m``)."""
    reject_unknown(table, [*sorted(SSM_RANGES), "entry_zone"], where)
    kw: dict[str, Any] = {}
    for k in table:
        if k == "entry_zone":
            kw["entry_zones"] = _entry_zones(table[k], f"{where}.entry_zone")
            continue
        lo, hi = SSM_RANGES[k]
        allowed = f"{lo:g}..{hi:g}" + (" (and > 1)" if k == "braking_factor" else
                                       " or inf (not stated)" if k == "sensing_range_m" else "")
        kw[k] = _checked(table, k, where, allowed, 0.0,
                         lambda v, lo=lo, hi=hi, k=k: (lo <= v <= hi and (k != "braking_factor"
                                                                         or v > 1))
                         or (k == "sensing_range_m" and v == math.inf))  # fmt: skip
    return SsmParams(**kw)


def _entry_zones(raw: Any, where: str) -> tuple[EntryZone, ...]:
    """``[[ssm.entry_zone]]``: axis-aligned boxes where a person can first appear."""
    if not isinstance(raw, list):
        raise ConfigError(f"{where} must be an array of tables ([[ssm.entry_zone]])")
    zones = []
    for k, z in enumerate(raw):
        w = f"{where}[{k}]"
        if not isinstance(z, Mapping):
            raise ConfigError(f"{w} must be a table")
        reject_unknown(z, ("name", "center_m", "size_m"), w)
        name = z.get("name", f"entry{k}")
        if not isinstance(name, str) or not name:
            raise ConfigError.invalid("name", name, "a non-empty string", w)
        allowed = {"center_m": f"x, y, z within ±{MAX_EXTENT_M:g} [m]",
                   "size_m": f"3 edge lengths in (0, {MAX_EXTENT_M:g}] [m]"}  # fmt: skip
        center = toml_vector(z, "center_m", 3, w, allowed["center_m"])
        size = toml_vector(z, "size_m", 3, w, allowed["size_m"])
        for key, ok in (("center_m", np.abs(center) <= MAX_EXTENT_M),
                        ("size_m", (size > 0) & (size <= MAX_EXTENT_M))):  # fmt: skip
            if not np.all(ok):
                raise ConfigError.invalid(key, z[key], allowed[key], w)
        c, e = center.tolist(), size.tolist()
        zones.append(EntryZone(name, (c[0], c[1], c[2]), (e[0], e[1], e[2])))
    return tuple(zones)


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
    dwell = _checked(table, "dwell_s", where, f"0..{MAX_DWELL_S:g} [s]", 0.0,
                     lambda v: 0 <= v <= MAX_DWELL_S)  # fmt: skip
    if given[0] in ("q_deg", "q_rad"):
        if "branch" in table:
            raise ConfigError(f"{where}.branch only applies to position_m stations")
        return _joint_station(arm, name, table, given[0], where, margin_m, dwell)
    p = toml_vector(table, "position_m", 3, where, "3 finite numbers: x, y, z [m]")
    if not np.all(np.isfinite(p)):
        raise ConfigError.invalid("position_m", table["position_m"], "3 finite numbers", where)
    try:
        sols = ik(arm, p)
    except UnreachableError as exc:
        raise ConfigError(f"{where}.position_m = {p.tolist()} is unreachable: {exc}") from None
    branch = table.get("branch")
    if branch is not None and branch not in BRANCHES:
        raise ConfigError(f"{where}.branch = {branch!r}; allowed: {', '.join(BRANCHES)}")
    ok, reasons = [], []
    for s in sols:
        m = float(singularity_margin(arm, s.q[:3]))
        if not s.within_limits:
            reasons.append(f"{s.branch}: outside the joint limits")
        elif m < margin_m:
            reasons.append(f"{s.branch}: singularity margin {m:.4g} m < {margin_m:g} m")
        else:
            ok.append(s)
    if branch is not None:
        ok = [s for s in ok if s.branch == branch]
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


def _joint_station(arm: Arm, name: str, table: Mapping[str, Any], key: str, where: str,
                   margin_m: float, dwell: float) -> Station:  # fmt: skip
    q3 = toml_vector(table, key, 3, where, "3 finite numbers: q1, q2, q3")
    if not np.all(np.isfinite(q3)):
        raise ConfigError.invalid(key, table[key], "3 finite numbers: q1, q2, q3", where)
    deg = key == "q_deg"
    q = level_configuration(arm, np.radians(q3) if deg else q3)
    lim = arm.limits
    unit, conv = ("deg", math.degrees) if deg else ("rad", float)
    for j in range(4):
        if not lim.position_min[j] <= q[j] <= lim.position_max[j]:
            raise ConfigError(
                f"{where}.{key}: joint {j + 1} = {conv(q[j]):.6g} {unit}"
                + (" (q4 from the level cone)" if j == 3 else "")
                + f" is outside its limits [{conv(lim.position_min[j]):.6g}, "
                f"{conv(lim.position_max[j]):.6g}]"
            )
    m = float(singularity_margin(arm, q[:3]))
    if m < margin_m:
        raise ConfigError(
            f"{where}.{key}: singularity margin {m:.4g} m is below the cell's "
            f"singularity_margin_m = {margin_m:g} m"
        )
    return Station(name, q[None, :], ("joints",), None, dwell)


def _rotation_rpy(rpy_deg: FloatArray) -> FloatArray:
    """Rz(yaw)·Ry(pitch)·Rx(roll) from roll, pitch, yaw [deg] (scipy's extrinsic xyz)."""
    if not np.any(rpy_deg):
        return np.eye(3)
    from scipy.spatial.transform import Rotation  # only cells with rotated boxes need it

    R: FloatArray = Rotation.from_euler("xyz", rpy_deg, degrees=True).as_matrix()
    return R


def geometry_from_mapping(table: Mapping[str, Any], where: str) -> Geometry:
    """Read a ``[geometry]`` table: link and cone radii, the floor, ``[[geometry.box]]``."""
    reject_unknown(table, _GEOMETRY_FIELDS, where)
    lr = toml_vector(table, "link_radius_m", 4, where, "one radius or 4, 0..1 [m]",
                     [DEFAULT_LINK_RADIUS_M] * 4, broadcast=True)  # fmt: skip
    if not np.all((lr >= 0) & (lr <= MAX_RADIUS_M)):
        raise ConfigError.invalid("link_radius_m", table["link_radius_m"],
                                  f"radii 0..{MAX_RADIUS_M:g} [m]", where)  # fmt: skip
    cone = _checked(table, "cone_radius_m", where, f"0..{MAX_RADIUS_M:g} [m]",
                    DEFAULT_CONE_RADIUS_M, lambda v: 0 <= v <= MAX_RADIUS_M)  # fmt: skip
    floor = None
    if "floor_z_m" in table:
        z0 = _checked(table, "floor_z_m", where, f"a height within ±{MAX_EXTENT_M:g} [m]", 0.0,
                      lambda v: abs(v) <= MAX_EXTENT_M)  # fmt: skip
        floor = Plane("floor", np.array([0.0, 0.0, 1.0]), z0)
    raw_boxes = table.get("box", [])
    if not isinstance(raw_boxes, list):
        raise ConfigError(f"{where}.box must be an array of tables ([[geometry.box]])")
    boxes = []
    for k, b in enumerate(raw_boxes):
        w = f"{where}.box[{k}]"
        if not isinstance(b, Mapping):
            raise ConfigError(f"{w} must be a table")
        reject_unknown(b, _BOX_FIELDS, w)
        name = b.get("name", f"box{k}")
        if not isinstance(name, str):
            raise ConfigError.invalid("name", name, "a string", w)
        box_fields = {"center_m": f"x, y, z within ±{MAX_EXTENT_M:g} [m]",
                      "size_m": f"3 edge lengths in (0, {MAX_EXTENT_M:g}] [m]",
                      "rpy_deg": "roll, pitch, yaw within ±3600 [deg]"}  # fmt: skip
        center = toml_vector(b, "center_m", 3, w, box_fields["center_m"])
        size = toml_vector(b, "size_m", 3, w, box_fields["size_m"])
        rpy = toml_vector(b, "rpy_deg", 3, w, box_fields["rpy_deg"], [0.0] * 3)
        for key, ok in (("center_m", np.abs(center) <= MAX_EXTENT_M),
                        ("size_m", (size > 0) & (size <= MAX_EXTENT_M)),
                        ("rpy_deg", np.abs(rpy) <= 3600)):  # fmt: skip
            if not np.all(ok):
                raise ConfigError.invalid(key, b[key], box_fields[key], w)
        boxes.append(Box(name, center, size / 2, _rotation_rpy(rpy)))
    radii = (float(lr[0]), float(lr[1]), float(lr[2]), float(lr[3]))
    return Geometry(radii, cone, tuple(boxes), floor)


def _menu(data: Mapping[str, Any], source: str) -> tuple[str, ...]:
    flavors = toml_table(data, "menu", source).get("flavors")
    if not isinstance(flavors, list) or not flavors or not all(isinstance(f, str) for f in flavors):
        raise ConfigError(
            f"{source}: menu.flavors = {flavors!r}; allowed: a non-empty list of names"
        )
    menu = tuple(" ".join(f.split()).lower() for f in flavors)
    if not all(menu):
        raise ConfigError(f"{source}: menu.flavors = {flavors!r}: a name is empty")
    odd = [f for f in flavors if "," in f or "#" in f]
    if odd:
        raise ConfigError(f"{source}: menu.flavors name {odd[0]!r} contains ',' or '#'; "
                          "allowed: names without them (orders separate flavors with commas "
                          "and '#' starts a comment)")  # fmt: skip
    dup = sorted({f for f in menu if menu.count(f) > 1})
    if dup:
        raise ConfigError(f"{source}: menu.flavors lists {', '.join(dup)} more than once")
    clash = sorted(set(menu) & set(ROLES))
    if clash:
        raise ConfigError(
            f"{source}: menu.flavors may not use the station roles {', '.join(clash)}"
        )
    return menu


def cell_from_mapping(data: Mapping[str, Any], source: str = "cell") -> Cell:
    """Build and validate a :class:`~conebot.model.cell.Cell` from a parsed TOML document.

    Raises:
        ConfigError: Naming ``source``, the table and field, the value and what is allowed.
    """
    top_unknown = sorted(set(data) - set(_TOP_TABLES))
    if top_unknown:
        raise ConfigError(
            f"{source}: unknown table(s) {', '.join(top_unknown)}; allowed: "
            + ", ".join(_TOP_TABLES)
        )
    c = toml_table(data, "cell", source)
    where = f"{source}: cell"
    reject_unknown(c, _CELL_FIELDS, where)
    max_cycle = _checked(c, "max_cycle_s", where, f"(0, {MAX_CYCLE_S:g}] [s]",
                         DEFAULT_MAX_CYCLE_S, lambda v: 0 < v <= MAX_CYCLE_S)  # fmt: skip
    margin = _checked(c, "singularity_margin_m", where, "0..10 [m]", DEFAULT_MARGIN_M,
                      lambda v: 0 <= v <= 10)  # fmt: skip
    clearance = _checked(c, "clearance_m", where, f"0..{MAX_CLEARANCE_M:g} [m]",
                         DEFAULT_CLEARANCE_M, lambda v: 0 <= v <= MAX_CLEARANCE_M)  # fmt: skip
    cone = None
    if "cone_accel_max_mps2" in c:
        lo, hi = CONE_ACCEL_RANGE
        cone = _checked(c, "cone_accel_max_mps2", where, f"{lo:g}..{hi:g} [m/s²]", 0.0,
                        lambda v: lo <= v <= hi)  # fmt: skip
    geometry = geometry_from_mapping(toml_table(data, "geometry", source, required=False),
                                     f"{source}: geometry")  # fmt: skip
    arm = arm_from_mapping(toml_table(data, "arm", source), f"{source}: arm",
                           geometry.link_radius)  # fmt: skip
    menu = _menu(data, source)
    check_portions(arm.dynamics, menu, source)
    st = toml_table(data, "stations", source)
    lowered: dict[str, str] = {}
    for raw in st:
        key = " ".join(raw.split()).lower()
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
        raise ConfigError.invalid("name", name, "a string", where)
    ssm = ssm_from_mapping(toml_table(data, "ssm", source, required=False), f"{source}: ssm")
    driver = driver_from_mapping(toml_table(data, "driver", source, required=False),
                                 f"{source}: driver")  # fmt: skip
    cell = Cell(name, arm, stations, menu, max_cycle, margin, cone, source, geometry, ssm,
                clearance, driver)  # fmt: skip
    fixtures = [b.name for b in geometry.boxes] + (["floor"] if geometry.floor else [])
    checked = {key: _clear_station(cell, stations[key], st[raw], f"{source}: stations.{raw}",
                                   fixtures) for key, raw in lowered.items()}  # fmt: skip
    checked = {key: hold_station(arm, checked[key], menu, f"{source}: stations.{raw}")
               for key, raw in lowered.items()}  # fmt: skip
    return replace(cell, stations=checked)


def _clear_station(cell: Cell, station: Station, table: Mapping[str, Any], where: str,
                   fixtures: list[str]) -> Station:  # fmt: skip
    """The station's fixture allowance, and only those options that keep the clearance."""
    near = table.get("near", [])
    if not isinstance(near, list) or not all(isinstance(n, str) for n in near):
        raise ConfigError.invalid("near", near, "a list of fixture names", where)
    unknown = [n for n in near if n not in fixtures]
    if unknown:
        raise ConfigError(f"{where}.near names {unknown[0]!r}, which is no fixture; fixtures: "
                          f"{', '.join(fixtures) or 'none'}")  # fmt: skip
    allowed = f"0..clearance_m ({cell.clearance_m:g}) [m]"
    near_c = _checked(table, "near_clearance_m", where, allowed, 0.0,
                      lambda v: 0 <= v <= cell.clearance_m)  # fmt: skip
    st = replace(station, near=tuple(near), near_clearance_m=near_c)
    keep, why = [], []
    for k, q in enumerate(st.options):
        worst = None
        for shape, fixture, d in static_clearances(cell, q):
            need = (near_c if fixture in st.near
                    else 0.0 if fixture in _SHAPES else cell.clearance_m)  # fmt: skip
            if d < need and (worst is None or d - need < worst[2] - worst[3]):
                worst = (shape, fixture, d, need)
        if worst is None:
            keep.append(k)
        else:
            shape, fixture, d, need = worst
            inside = "inside" if d < 0 else "within the clearance of"
            why.append(f"{st.branches[k]}: {shape} is {inside} {fixture} ({d:.4g} m, needs "
                       f"{need:g} m)")  # fmt: skip
    if not keep:
        raise ConfigError(f"{where}: the arm cannot stand at this station: "
                          + "; ".join(why))  # fmt: skip
    return replace(st, options=st.options[keep], branches=tuple(st.branches[k] for k in keep))
