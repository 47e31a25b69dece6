"""Shared timing helper for the benchmarks."""

from __future__ import annotations

import math
import time
from collections.abc import Callable


def best(f: Callable[[], object], number: int, repeat: int = 5) -> float:
    """Best-of-``repeat`` mean seconds per call over ``number`` calls."""
    out = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        out = min(out, (time.perf_counter() - t0) / number)
    return out
