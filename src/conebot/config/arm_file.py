"""Arm tables: ``[arm]`` in an arm or cell file, validated where the user wrote each field."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from conebot._validate import reject_unknown, toml_number, toml_vector
from conebot.config.inertia_file import dynamics_from_mapping
from conebot.config.toml import read_toml
from conebot.errors import ConfigError
from conebot.model.arm import Arm, JointLimits
from conebot.model.cell import DEFAULT_LINK_RADIUS_M

_ARM_FIELDS = {
    "name": "a label",
    "d1_m": "0..100 [m]",
    "a2_m": "(0, 100] [m]",
    "a3_m": "(0, 100] [m]",
    "a4_m": "0..100 [m]",
    "gamma_deg": "(-180, 180) [deg]",
    "position_min_deg": "one number or 4, -3600..3600 [deg]",
    "position_max_deg": "one number or 4, -3600..3600, above position_min_deg [deg]",
    "velocity_max_deg_s": "one number or 4, 0.001..1e6, or inf [deg/s]",
    "acceleration_max_deg_s2": "one number or 4, 0.001..1e7 [deg/s²]",
    "jerk_max_deg_s3": "one number or 4, 0.001..1e9, or inf [deg/s³]",
    "dynamics": "a table [arm.dynamics] (see conebot.config.inertia_file)",
    "payload": "a table [arm.payload] (needs [arm.dynamics])",
}
_REQUIRED = ("d1_m", "a2_m", "a3_m", "a4_m", "gamma_deg", "acceleration_max_deg_s2")
_LENGTHS = {"d1_m": (0.0, False), "a2_m": (0.0, True), "a3_m": (0.0, True), "a4_m": (0.0, False)}
MAX_LENGTH_M = 100.0
_PER_JOINT = {  # field: (default [deg…], lower, upper, inf allowed)
    "position_min_deg": (-180.0, -3600.0, 3600.0, False),
    "position_max_deg": (180.0, -3600.0, 3600.0, False),
    "velocity_max_deg_s": (math.inf, 1e-3, 1e6, True),
    "acceleration_max_deg_s2": (math.nan, 1e-3, 1e7, False),
    "jerk_max_deg_s3": (math.inf, 1e-3, 1e9, True),
}
"""Ranges a planner can work with: beyond them laws degenerate (ruckig fails near 1e-300) or
moves shrink below the verifier's resolution."""


def _per_joint(table: Mapping[str, Any], key: str, where: str) -> tuple[float, ...]:
    """A per-joint limit field, checked in the units the user wrote, returned in radians."""
    default, lo, hi, inf_ok = _PER_JOINT[key]
    allowed = _ARM_FIELDS[key]
    vals = toml_vector(table, key, 4, where, allowed, [default] * 4, broadcast=True)
    for j, v in enumerate(vals.tolist()):
        if not (lo <= v <= hi or (inf_ok and v == math.inf)):
            raise ConfigError.invalid(
                key, table[key], allowed, where, why=f"invalid for joint {j + 1} ({v:g})"
            )
    return tuple(math.radians(v) for v in vals.tolist())


_RADII = (DEFAULT_LINK_RADIUS_M,) * 4


def arm_from_mapping(table: Any, where: str = "arm", link_radii: tuple[float, ...] = _RADII) -> Arm:
    """Build an :class:`~conebot.model.arm.Arm` from an ``[arm]`` table (degrees and metres).

    Args:
        table: Mapping with the keys of ``[arm]`` in an arm or cell file (the optional
            ``[arm.dynamics]`` and ``[arm.payload]`` are read by
            :mod:`conebot.config.inertia_file`).
        where: Location prefix used in error messages, e.g. ``"cell.toml: arm"``.
        link_radii: Capsule radii of links 1..4 [m], for default link inertias.

    Raises:
        ConfigError: Naming the field, the bad value and the allowed range.

    Example:
        >>> arm_from_mapping({"d1_m": 1, "a2_m": 1, "a3_m": 1, "a4_m": 1, "gamma_deg": 45,
        ...                   "acceleration_max_deg_s2": 10}).reach
        2.0
    """
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table, got {table!r}")
    reject_unknown(table, list(_ARM_FIELDS), where)
    missing = [k for k in _REQUIRED if k not in table]
    if missing:
        raise ConfigError(f"{where}: missing required field(s) {', '.join(missing)}")
    geom = {k: toml_number(table, k, where, _ARM_FIELDS[k]) for k in _REQUIRED[:5]}
    for k, (lo, strict) in _LENGTHS.items():
        v = geom[k]
        if not ((v > lo if strict else v >= lo) and v <= MAX_LENGTH_M):
            raise ConfigError.invalid(k, table[k], _ARM_FIELDS[k], where)
    gamma_deg = geom["gamma_deg"]
    if not -180.0 < gamma_deg < 180.0:
        raise ConfigError.invalid("gamma_deg", table["gamma_deg"], "(-180, 180)", where)
    limits = {k: _per_joint(table, k, where) for k in _PER_JOINT}
    for j, (lo, hi) in enumerate(
        zip(limits["position_min_deg"], limits["position_max_deg"], strict=True)
    ):
        if not lo < hi:
            raise ConfigError(
                f"{where}: position_min of joint {j + 1} ({math.degrees(lo):g} deg) must be "
                f"below position_max ({math.degrees(hi):g} deg) (fields position_min_deg, "
                "position_max_deg)"
            )
    name = table.get("name", "arm")
    if not isinstance(name, str):
        raise ConfigError.invalid("name", name, "a string", where)
    dynamics = None
    if "dynamics" in table:
        lengths = (geom["d1_m"], geom["a2_m"], geom["a3_m"], geom["a4_m"])
        dynamics = dynamics_from_mapping(
            table["dynamics"], table.get("payload", {}), lengths, link_radii, where
        )
    elif "payload" in table:
        raise ConfigError(f"{where}.payload needs an [arm.dynamics] table (torque_max_nm at least)")
    return Arm(
        d1=geom["d1_m"],
        a2=geom["a2_m"],
        a3=geom["a3_m"],
        a4=geom["a4_m"],
        gamma=math.radians(gamma_deg),
        limits=JointLimits(
            position_min=limits["position_min_deg"],
            position_max=limits["position_max_deg"],
            velocity=limits["velocity_max_deg_s"],
            acceleration=limits["acceleration_max_deg_s2"],
            jerk=limits["jerk_max_deg_s3"],
            source=where,
        ),
        name=name,
        source=where,
        dynamics=dynamics,
    )


def load_arm(path: str | Path) -> Arm:
    """Load an arm from a TOML file with an ``[arm]`` table (see the module docstring).

    Raises:
        ConfigError: Naming the file, the field, the bad value and the allowed range.
    """
    data = read_toml(path)
    if "arm" not in data:
        raise ConfigError(f"{path}: no [arm] table; expected fields {', '.join(_ARM_FIELDS)}")
    return arm_from_mapping(data["arm"], where=f"{path}: arm")
