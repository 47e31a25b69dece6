"""The ``[driver]`` table of a cell document: control rate, watchdog, tolerances, servos."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from conebot._validate import reject_unknown, toml_number, toml_vector
from conebot.errors import ConfigError
from conebot.model.cell import DXL_MODELS, DriverParams

_FIELDS = (
    "rate_hz",
    "watchdog_s",
    "tracking_tolerance_deg",
    "station_tolerance_deg",
    "lost_frames_max",
    "baud",
    "ids",
    "models",
    "zero_offset_deg",
    "direction",
    "gear_ratio",
)
RATE_RANGE_HZ = (10.0, 1000.0)
WATCHDOG_RANGE_S = (0.02, 2.54)
"""Dynamixel's bus watchdog counts 1..127 units of 20 ms."""
BAUDS = (9600, 57600, 115200, 1_000_000, 2_000_000, 3_000_000, 4_000_000)
"""Baud rates an XM servo supports (its control table's Baud Rate choices) that the
dynamixel-sdk port handler can set (it has no 4.5 Mbit/s)."""
MAX_ID = 252
"""Highest Dynamixel id (253 is reserved, 254 is broadcast)."""


def _ranged(
    table: Mapping[str, Any], key: str, where: str, lo: float, hi: float, unit: str, default: float
) -> float:
    allowed = f"{lo:g}..{hi:g} [{unit}]"
    v = toml_number(table, key, where, allowed, default)
    if not lo <= v <= hi:
        raise ConfigError.invalid(key, table[key], allowed, where)
    return v


def _ints(
    table: Mapping[str, Any], key: str, where: str, allowed: str, ok: Any, default: tuple[int, ...]
) -> tuple[int, ...]:
    if key not in table:
        return default
    value = table[key]
    if (
        not isinstance(value, list)
        or len(value) != 4
        or any(isinstance(v, bool) or not isinstance(v, int) or not ok(v) for v in value)
    ):
        raise ConfigError.invalid(key, value, allowed, where)
    return tuple(value)


def driver_from_mapping(table: Mapping[str, Any], where: str) -> DriverParams:
    """Read a ``[driver]`` table (see :class:`~conebot.model.cell.DriverParams`).

    Raises:
        ConfigError: Naming ``where``, the field, the value as written and what is allowed.

    Example:
        >>> driver_from_mapping({"rate_hz": 250}, "cell.toml: driver").rate_hz
        250.0
    """
    reject_unknown(table, _FIELDS, where)
    d = DriverParams()
    rate = _ranged(table, "rate_hz", where, *RATE_RANGE_HZ, "Hz", d.rate_hz)
    watchdog = _ranged(table, "watchdog_s", where, *WATCHDOG_RANGE_S, "s", d.watchdog_s)
    tol_allowed = "4 numbers (or one) in (0, 90] [deg]"
    tol = toml_vector(
        table,
        "tracking_tolerance_deg",
        4,
        where,
        tol_allowed,
        [math.degrees(x) for x in d.tracking_tolerance],
        broadcast=True,
    )
    if not all(0 < x <= 90 for x in tol):
        raise ConfigError.invalid(
            "tracking_tolerance_deg", table["tracking_tolerance_deg"], tol_allowed, where
        )
    station = _ranged(
        table, "station_tolerance_deg", where, 1e-3, 10.0, "deg", math.degrees(d.station_tolerance)
    )
    lost = _ranged(table, "lost_frames_max", where, 0, 100, "frames", d.lost_frames_max)
    if lost != int(lost):
        raise ConfigError.invalid(
            "lost_frames_max", table["lost_frames_max"], "an integer 0..100", where
        )
    baud = d.baud
    if "baud" in table:
        baud = table["baud"]
        if isinstance(baud, bool) or baud not in BAUDS:
            raise ConfigError.invalid("baud", baud, ", ".join(map(str, BAUDS)), where)
    ids = _ints(
        table, "ids", where, f"4 distinct integers 0..{MAX_ID}", lambda v: 0 <= v <= MAX_ID, ()
    )
    if len(set(ids)) != len(ids):
        raise ConfigError.invalid("ids", table["ids"], f"4 distinct integers 0..{MAX_ID}", where)
    models: tuple[str, ...] = ()
    if "models" in table:
        m = table["models"]
        if (
            not isinstance(m, list)
            or len(m) != 4
            or any(not isinstance(x, str) or x.upper() not in DXL_MODELS for x in m)
        ):
            raise ConfigError.invalid("models", m, f"4 of {', '.join(DXL_MODELS)}", where)
        models = tuple(x.upper() for x in m)
    offset = toml_vector(
        table, "zero_offset_deg", 4, where, "4 numbers in [-360, 360] [deg]", [0.0] * 4
    )
    if not all(abs(x) <= 360 for x in offset):
        raise ConfigError.invalid(
            "zero_offset_deg", table["zero_offset_deg"], "4 numbers in [-360, 360] [deg]", where
        )
    direction = _ints(
        table, "direction", where, "4 of 1 or -1", lambda v: v in (1, -1), d.direction
    )
    gear = toml_vector(table, "gear_ratio", 4, where, "4 numbers in [0.01, 1000]", [1.0] * 4)
    if not all(0.01 <= g <= 1000 for g in gear):
        raise ConfigError.invalid(
            "gear_ratio", table["gear_ratio"], "4 numbers in [0.01, 1000]", where
        )
    return DriverParams(
        rate,
        watchdog,
        tuple(math.radians(x) for x in tol),
        math.radians(station),
        int(lost),
        int(baud),
        ids,
        models,
        tuple(math.radians(x) for x in offset),
        direction,
        tuple(float(g) for g in gear),
    )
