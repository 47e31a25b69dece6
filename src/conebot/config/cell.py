"""Cell documents: ``[cell]``, ``[menu]``, ``[stations.*]``, ``[geometry]`` and ``[ssm]``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from conebot._validate import FloatArray, reject_unknown, toml_number, toml_table, toml_vector
from conebot.config.arm import arm_from_mapping
from conebot.errors import ConfigError, UnreachableError
from conebot.ik.closed_form import BRANCHES, ik
from conebot.model.arm import Arm
from conebot.model.kinematics import level_configuration
from conebot.model.shapes import Box, Plane
from conebot.model.singularity import singularity_margin
from conebot.planning.cell import (
    DEFAULT_CONE_RADIUS_M,
    DEFAULT_LINK_RADIUS_M,
    DEFAULT_MARGIN_M,
    DEFAULT_MAX_CYCLE_S,
    ROLES,
    SSM_RANGES,
    Cell,
    Geometry,
    SsmParams,
    Station,
)

_TOP_TABLES = ("cell", "arm", "menu", "stations", "geometry", "ssm")
_CELL_FIELDS = ("name", "max_cycle_s", "singularity_margin_m", "cone_accel_max_mps2")
_STATION_FIELDS = ("q_deg", "q_rad", "position_m", "branch", "dwell_s")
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
    """Read an ``[ssm]`` table (field names as in :class:`~conebot.planning.cell.SsmParams`)."""
    reject_unknown(table, sorted(SSM_RANGES), where)
    kw = {}
    for k in table:
        lo, hi = SSM_RANGES[k]
        allowed = f"{lo:g}..{hi:g}" + (" (and > 1)" if k == "braking_factor" else "")
        kw[k] = _checked(table, k, where, allowed, 0.0,
                         lambda v, lo=lo, hi=hi, k=k: lo <= v <= hi and (k != "braking_factor"
                                                                        or v > 1))  # fmt: skip
    return SsmParams(**kw)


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
    dwell = _checked(table, "dwell_s", where, "finite and ≥ 0 [s]", 0.0,
                     lambda v: math.isfinite(v) and v >= 0)  # fmt: skip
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
    lr = toml_vector(table, "link_radius_m", 4, where, "one radius or 4, finite and ≥ 0 [m]",
                     [DEFAULT_LINK_RADIUS_M] * 4, broadcast=True)  # fmt: skip
    if not np.all(np.isfinite(lr) & (lr >= 0)):
        raise ConfigError.invalid("link_radius_m", table["link_radius_m"],
                                  "radii finite and ≥ 0 [m]", where)  # fmt: skip
    cone = _checked(table, "cone_radius_m", where, "finite and ≥ 0 [m]", DEFAULT_CONE_RADIUS_M,
                    lambda v: math.isfinite(v) and v >= 0)  # fmt: skip
    floor = None
    if "floor_z_m" in table:
        z0 = _checked(table, "floor_z_m", where, "a finite height [m]", 0.0, math.isfinite)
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
        center = toml_vector(b, "center_m", 3, w, "x, y, z, finite [m]")
        size = toml_vector(b, "size_m", 3, w, "3 edge lengths, finite and > 0 [m]")
        rpy = toml_vector(b, "rpy_deg", 3, w, "roll, pitch, yaw, finite [deg]", [0.0] * 3)
        for key, ok in (("center_m", np.isfinite(center)),
                        ("size_m", np.isfinite(size) & (size > 0)),
                        ("rpy_deg", np.isfinite(rpy))):  # fmt: skip
            if not np.all(ok):
                raise ConfigError.invalid(key, b[key], "finite numbers (sizes > 0)", w)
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
    """Build and validate a :class:`~conebot.planning.cell.Cell` from a parsed TOML document.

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
    max_cycle = _checked(c, "max_cycle_s", where, "> 0 [s]", DEFAULT_MAX_CYCLE_S,
                         lambda v: math.isfinite(v) and v > 0)  # fmt: skip
    margin = _checked(c, "singularity_margin_m", where, "≥ 0 [m]", DEFAULT_MARGIN_M,
                      lambda v: math.isfinite(v) and v >= 0)  # fmt: skip
    cone = None
    if "cone_accel_max_mps2" in c:
        cone = _checked(c, "cone_accel_max_mps2", where, "> 0 [m/s²]", 0.0,
                        lambda v: math.isfinite(v) and v > 0)  # fmt: skip
    arm = arm_from_mapping(toml_table(data, "arm", source), where=f"{source}: arm")
    menu = _menu(data, source)
    st = toml_table(data, "stations", source)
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
        raise ConfigError.invalid("name", name, "a string", where)
    geometry = geometry_from_mapping(toml_table(data, "geometry", source, required=False),
                                     f"{source}: geometry")  # fmt: skip
    ssm = ssm_from_mapping(toml_table(data, "ssm", source, required=False), f"{source}: ssm")
    return Cell(name, arm, stations, menu, max_cycle, margin, cone, source, geometry, ssm)
