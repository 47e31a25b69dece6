"""The ``[stations.*]`` tables of a cell document: where the arm stops, and how.

A station is given by its joints (``q_deg`` or ``q_rad``, q4 from the level cone) or by a TCP
position solved by closed-form IK (``position_m``, optionally one ``branch``); only options
within the joint limits and the cell's singularity margin are kept. Once the cell's fixtures
are known, :func:`clear_station` keeps only the options that clear them (``near`` and
``near_clearance_m`` allow one closer). :func:`~conebot.config.cell_file.cell_from_mapping`
calls both for each station.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from conebot._validate import reject_unknown, toml_number, toml_vector
from conebot.collision.pairs import SHAPES as _SHAPES
from conebot.collision.pairs import static_clearances
from conebot.errors import ConfigError, UnreachableError
from conebot.ik.closed_form import BRANCHES, ik
from conebot.model.arm import Arm
from conebot.model.cell import Cell, Station
from conebot.model.kinematics import level_configuration
from conebot.model.singularity import singularity_margin

_FIELDS = ("q_deg", "q_rad", "position_m", "branch", "dwell_s", "near", "near_clearance_m")
MAX_DWELL_S = 3600.0
"""The longest dwell at a station [s]: an hour."""


def station_from_mapping(arm: Arm, name: str, table: Any, where: str, margin_m: float) -> Station:
    """Read one ``[stations.NAME]`` table: joints, or a TCP position and its usable IK branches.

    Raises:
        ConfigError: Naming ``where``, the field, the value and what is allowed (or why no
            IK branch of a position is usable).
    """
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table, got {table!r}")
    reject_unknown(table, _FIELDS, where)
    given = [k for k in ("q_deg", "q_rad", "position_m") if k in table]
    if len(given) != 1:
        raise ConfigError(
            f"{where}: give exactly one of q_deg, q_rad (joints q1..q3) or position_m "
            f"(TCP x, y, z), got {given or 'none'}"
        )
    dwell = toml_number(
        table, "dwell_s", where, f"0..{MAX_DWELL_S:g} [s]", 0.0, ok=lambda v: 0 <= v <= MAX_DWELL_S
    )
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


def _joint_station(
    arm: Arm,
    name: str,
    table: Mapping[str, Any],
    key: str,
    where: str,
    margin_m: float,
    dwell: float,
) -> Station:
    """A station given by its joints (``q_deg`` or ``q_rad``): within the limits, off the
    singular set by the cell's margin."""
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


def clear_station(
    cell: Cell, station: Station, table: Mapping[str, Any], where: str, fixtures: list[str]
) -> Station:
    """The station's fixture allowance (``near``, ``near_clearance_m``), and only those of its
    options that keep the clearance to every fixture.

    Raises:
        ConfigError: When ``near`` names no fixture, or no option keeps the clearance.
    """
    near = table.get("near", [])
    if not isinstance(near, list) or not all(isinstance(n, str) for n in near):
        raise ConfigError.invalid("near", near, "a list of fixture names", where)
    unknown = [n for n in near if n not in fixtures]
    if unknown:
        raise ConfigError(
            f"{where}.near names {unknown[0]!r}, which is no fixture; fixtures: "
            f"{', '.join(fixtures) or 'none'}"
        )
    allowed = f"0..clearance_m ({cell.clearance_m:g}) [m]"
    near_c = toml_number(
        table, "near_clearance_m", where, allowed, 0.0, ok=lambda v: 0 <= v <= cell.clearance_m
    )
    st = replace(station, near=tuple(near), near_clearance_m=near_c)
    keep, why = [], []
    for k, q in enumerate(st.options):
        worst = None
        for shape, fixture, d in static_clearances(cell, q):
            need = near_c if fixture in st.near else 0.0 if fixture in _SHAPES else cell.clearance_m
            if d < need and (worst is None or d - need < worst[2] - worst[3]):
                worst = (shape, fixture, d, need)
        if worst is None:
            keep.append(k)
        else:
            shape, fixture, d, need = worst
            inside = "inside" if d < 0 else "within the clearance of"
            why.append(
                f"{st.branches[k]}: {shape} is {inside} {fixture} ({d:.4g} m, needs {need:g} m)"
            )
    if not keep:
        raise ConfigError(f"{where}: the arm cannot stand at this station: " + "; ".join(why))
    return replace(st, options=st.options[keep], branches=tuple(st.branches[k] for k in keep))
