"""Edge validators: turn user input into clean float64 arrays or raise InputError."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from conebot.errors import InputError

FloatArray = NDArray[np.float64]


def check_array(value: ArrayLike, last: int, name: str) -> FloatArray:
    """Return ``value`` as a finite float64 array whose last axis has length ``last``.

    Args:
        value: Anything numpy can turn into an array.
        last: Required length of the last axis.
        name: Name used in error messages (e.g. ``"q"``).

    Raises:
        InputError: If the value is not numeric, has the wrong last axis or is not finite.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name} must be numeric, got {value!r}") from exc
    if arr.ndim == 0 or arr.shape[-1] != last:
        raise InputError(f"{name} must have shape (..., {last}), got shape {arr.shape}")
    if arr.ndim == 1:  # single configuration: math.isfinite is ~10x cheaper than a ufunc here
        bad_values = [v for v in arr.tolist() if not math.isfinite(v)]
        if bad_values:
            raise InputError(f"{name} must be finite, got {bad_values[0]} in {name}")
        return arr
    if not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].ravel()[0]
        raise InputError(f"{name} must be finite, got {bad} in {name}")
    return arr
