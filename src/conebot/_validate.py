"""Edge parsers, one of each: arrays, finite numbers from text, TOML numbers and vectors.

Inner code trusts its inputs; everything a user hands in passes through one of these.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from conebot.errors import ConfigError, InputError

FloatArray = NDArray[np.float64]


MAX_MAGNITUDE = 1e6
"""Largest magnitude any array input may hold: 1000 km, 10⁶ rad (angles lose no precision
that matters below it), 10⁶ rad/s. Beyond it sums of angles and squares of speeds overflow
into inf and NaN, so it is refused, not computed."""


def check_array(value: ArrayLike, last: int, name: str) -> FloatArray:
    """Return ``value`` as a finite float64 array whose last axis has length ``last``.

    Args:
        value: Anything numpy can turn into an array.
        last: Required length of the last axis.
        name: Name used in error messages (e.g. ``"q"``).

    Raises:
        InputError: If the value is not numeric, has the wrong last axis, is not finite or
            exceeds :data:`MAX_MAGNITUDE`.

    Example:
        >>> check_array([1, 2, 3], 3, "p").dtype
        dtype('float64')
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InputError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim == 0 or arr.shape[-1] != last:
        raise InputError(f"{name} must have shape (..., {last}), got shape {arr.shape}")
    if arr.ndim == 1:  # single configuration: plain comparisons are ~10x cheaper than ufuncs
        bad_values = [v for v in arr.tolist() if not -MAX_MAGNITUDE <= v <= MAX_MAGNITUDE]
        if bad_values:
            _refuse(name, bad_values[0])
        return arr
    if not np.all(np.abs(arr) <= MAX_MAGNITUDE):  # NaN fails the comparison too
        _refuse(name, float(arr[~(np.abs(arr) <= MAX_MAGNITUDE)].ravel()[0]))
    return arr


def _refuse(name: str, bad: float) -> None:
    if not math.isfinite(bad):
        raise InputError(f"{name} must be finite, got {bad} in {name}")
    raise InputError(f"{name} holds {bad:g}, out of range; allowed: |{name}| ≤ {MAX_MAGNITUDE:g}")


def parse_float(text: str, name: str, allowed: str = "a finite number") -> float:
    """A finite float from text (a command-line word, a CSV cell, a spec field).

    Raises:
        InputError: Naming ``name`` and the text as written.

    Example:
        >>> parse_float("1e-3", "T0")
        0.001
    """
    try:
        value = float(text)
    except ValueError:
        raise InputError.invalid(name, text, allowed, why="not a number") from None
    if not math.isfinite(value):
        raise InputError.invalid(name, text, allowed, why="not finite")
    return value


def toml_number(
    table: Mapping[str, Any],
    key: str,
    where: str,
    allowed: str,
    default: float | None = None,
    *,
    ok: Callable[[float], bool] | None = None,
) -> float:
    """A number field of a TOML table (int or float, not bool); NaN is refused.

    Args:
        table: The table.
        key: The field name.
        where: Location of the table for messages (``"cell.toml: cell"``).
        allowed: What is allowed, for messages.
        default: Value when the field is absent (None: the field is required).
        ok: A condition a given value must also meet (not checked on the default).

    Raises:
        ConfigError: Naming ``where.key``, the value and ``allowed``.
    """
    if key not in table:
        if default is None:
            raise ConfigError(f"{where}: missing required field {key} ({allowed})")
        return default
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError.invalid(key, value, allowed, where, why="not a number")
    out = float(value)
    if math.isnan(out):
        raise ConfigError.invalid(key, value, allowed, where, why="not a number (NaN)")
    if ok is not None and not ok(out):
        raise ConfigError.invalid(key, value, allowed, where)
    return out


def toml_vector(
    table: Mapping[str, Any],
    key: str,
    n: int,
    where: str,
    allowed: str,
    default: list[float] | None = None,
    *,
    broadcast: bool = False,
) -> FloatArray:
    """A list of ``n`` finite numbers from a TOML table (one number repeats when ``broadcast``).

    Raises:
        ConfigError: Naming ``where.key``, the value and ``allowed``.
    """
    if key not in table:
        if default is None:
            raise ConfigError(f"{where}: missing required field {key} ({allowed})")
        return np.array(default, dtype=np.float64)
    value = table[key]
    items = value if isinstance(value, list) else [value] if broadcast else None
    if items is not None and broadcast and len(items) == 1:
        items = items * n
    if items is None or len(items) != n:
        raise ConfigError.invalid(key, value, allowed, where)
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in items):
        raise ConfigError.invalid(key, value, allowed, where, why="not a list of numbers")
    out: FloatArray = np.array([float(v) for v in items], dtype=np.float64)
    if np.any(np.isnan(out)):
        raise ConfigError.invalid(key, value, allowed, where, why="not a number (NaN)")
    return out


def toml_table(
    data: Mapping[str, Any], key: str, where: str, *, required: bool = True
) -> Mapping[str, Any]:
    """A sub-table ``[key]`` of a TOML document (a mapping, not a number or a list).

    Raises:
        ConfigError: When the table is missing (and required) or is not a table.
    """
    if key not in data:
        if required:
            raise ConfigError(f"{where}: missing [{key}] table")
        return {}
    value = data[key]
    if not isinstance(value, Mapping):
        raise ConfigError(f"{where}: {key} must be a table ([{key}]), got {value!r}")
    return value


def reject_unknown(
    table: Mapping[str, Any], allowed: tuple[str, ...] | list[str], where: str
) -> None:
    """Raise ConfigError naming every unknown field of a TOML table and the allowed ones."""
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(
            f"{where}: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}"
        )
