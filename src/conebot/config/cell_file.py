"""Cell documents: ``[cell]``, ``[menu]``, ``[geometry]``, ``[ssm]``, and the whole document
(its ``[stations.*]`` are read by :mod:`conebot.config.stations`, its ``[driver]`` by
:mod:`conebot.config.driver`, its ``[arm]`` by :mod:`conebot.config.arm_file`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from conebot._validate import FloatArray, reject_unknown, toml_number, toml_table, toml_vector
from conebot.config.arm_file import arm_from_mapping
from conebot.config.driver import driver_from_mapping
from conebot.config.inertia_file import check_portions, hold_station
from conebot.config.stations import clear_station, station_from_mapping
from conebot.errors import ConfigError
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
)
from conebot.model.shapes import Box, Plane

_TOP_TABLES = ("cell", "arm", "menu", "stations", "geometry", "ssm", "driver")
_CELL_FIELDS = ("name", "max_cycle_s", "singularity_margin_m", "cone_accel_max_mps2", "clearance_m")
MAX_CLEARANCE_M = 1.0
MAX_RADIUS_M = 1.0
MAX_EXTENT_M = 100.0
MAX_CYCLE_S = 86_400.0
CONE_ACCEL_RANGE = (1e-3, 1e3)
"""Ranges of cell fields: a day's cycle at most, fixtures within 100 m (a station's dwell:
:data:`~conebot.config.stations.MAX_DWELL_S`)."""
_GEOMETRY_FIELDS = ("link_radius_m", "cone_radius_m", "floor_z_m", "box")
_BOX_FIELDS = ("name", "center_m", "size_m", "rpy_deg")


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
        allowed = f"{lo:g}..{hi:g}" + (
            " (and > 1)"
            if k == "braking_factor"
            else " or inf (not stated)"
            if k == "sensing_range_m"
            else ""
        )
        v = toml_number(table, k, where, allowed)
        if not (
            (lo <= v <= hi and (k != "braking_factor" or v > 1))
            or (k == "sensing_range_m" and v == math.inf)
        ):
            raise ConfigError.invalid(k, table[k], allowed, where)
        kw[k] = v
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
        allowed = {
            "center_m": f"x, y, z within ±{MAX_EXTENT_M:g} [m]",
            "size_m": f"3 edge lengths in (0, {MAX_EXTENT_M:g}] [m]",
        }
        center = toml_vector(z, "center_m", 3, w, allowed["center_m"])
        size = toml_vector(z, "size_m", 3, w, allowed["size_m"])
        for key, ok in (
            ("center_m", np.abs(center) <= MAX_EXTENT_M),
            ("size_m", (size > 0) & (size <= MAX_EXTENT_M)),
        ):
            if not np.all(ok):
                raise ConfigError.invalid(key, z[key], allowed[key], w)
        c, e = center.tolist(), size.tolist()
        zones.append(EntryZone(name, (c[0], c[1], c[2]), (e[0], e[1], e[2])))
    return tuple(zones)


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
    lr = toml_vector(
        table,
        "link_radius_m",
        4,
        where,
        "one radius or 4, 0..1 [m]",
        [DEFAULT_LINK_RADIUS_M] * 4,
        broadcast=True,
    )
    if not np.all((lr >= 0) & (lr <= MAX_RADIUS_M)):
        raise ConfigError.invalid(
            "link_radius_m", table["link_radius_m"], f"radii 0..{MAX_RADIUS_M:g} [m]", where
        )
    cone = toml_number(
        table,
        "cone_radius_m",
        where,
        f"0..{MAX_RADIUS_M:g} [m]",
        DEFAULT_CONE_RADIUS_M,
        ok=lambda v: 0 <= v <= MAX_RADIUS_M,
    )
    floor = None
    if "floor_z_m" in table:
        z0 = toml_number(
            table,
            "floor_z_m",
            where,
            f"a height within ±{MAX_EXTENT_M:g} [m]",
            0.0,
            ok=lambda v: abs(v) <= MAX_EXTENT_M,
        )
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
        box_fields = {
            "center_m": f"x, y, z within ±{MAX_EXTENT_M:g} [m]",
            "size_m": f"3 edge lengths in (0, {MAX_EXTENT_M:g}] [m]",
            "rpy_deg": "roll, pitch, yaw within ±3600 [deg]",
        }
        center = toml_vector(b, "center_m", 3, w, box_fields["center_m"])
        size = toml_vector(b, "size_m", 3, w, box_fields["size_m"])
        rpy = toml_vector(b, "rpy_deg", 3, w, box_fields["rpy_deg"], [0.0] * 3)
        for key, ok in (
            ("center_m", np.abs(center) <= MAX_EXTENT_M),
            ("size_m", (size > 0) & (size <= MAX_EXTENT_M)),
            ("rpy_deg", np.abs(rpy) <= 3600),
        ):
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
        raise ConfigError(
            f"{source}: menu.flavors name {odd[0]!r} contains ',' or '#'; "
            "allowed: names without them (orders separate flavors with commas "
            "and '#' starts a comment)"
        )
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
    max_cycle = toml_number(
        c,
        "max_cycle_s",
        where,
        f"(0, {MAX_CYCLE_S:g}] [s]",
        DEFAULT_MAX_CYCLE_S,
        ok=lambda v: 0 < v <= MAX_CYCLE_S,
    )
    margin = toml_number(
        c, "singularity_margin_m", where, "0..10 [m]", DEFAULT_MARGIN_M, ok=lambda v: 0 <= v <= 10
    )
    clearance = toml_number(
        c,
        "clearance_m",
        where,
        f"0..{MAX_CLEARANCE_M:g} [m]",
        DEFAULT_CLEARANCE_M,
        ok=lambda v: 0 <= v <= MAX_CLEARANCE_M,
    )
    cone = None
    if "cone_accel_max_mps2" in c:
        lo, hi = CONE_ACCEL_RANGE
        cone = toml_number(
            c,
            "cone_accel_max_mps2",
            where,
            f"{lo:g}..{hi:g} [m/s²]",
            0.0,
            ok=lambda v: lo <= v <= hi,
        )
    geometry = geometry_from_mapping(
        toml_table(data, "geometry", source, required=False), f"{source}: geometry"
    )
    arm = arm_from_mapping(toml_table(data, "arm", source), f"{source}: arm", geometry.link_radius)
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
        key: station_from_mapping(arm, key, st[raw], f"{source}: stations.{raw}", margin)
        for key, raw in lowered.items()
    }
    name = c.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise ConfigError.invalid("name", name, "a string", where)
    ssm = ssm_from_mapping(toml_table(data, "ssm", source, required=False), f"{source}: ssm")
    driver = driver_from_mapping(
        toml_table(data, "driver", source, required=False), f"{source}: driver"
    )
    cell = Cell(
        name, arm, stations, menu, max_cycle, margin, cone, source, geometry, ssm, clearance, driver
    )
    fixtures = [b.name for b in geometry.boxes] + (["floor"] if geometry.floor else [])
    checked = {
        key: clear_station(cell, stations[key], st[raw], f"{source}: stations.{raw}", fixtures)
        for key, raw in lowered.items()
    }
    checked = {
        key: hold_station(arm, checked[key], menu, f"{source}: stations.{raw}")
        for key, raw in lowered.items()
    }
    return replace(cell, stations=checked)
