"""Shared timing helpers for the benchmarks."""

from __future__ import annotations

import math
import statistics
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


def interleaved(
    cases: dict[str, tuple[Callable[[], object], int]], repeat: int = 7
) -> dict[str, tuple[float, float]]:
    """Time several cases in turns: median and spread of the seconds per unit of each.

    Each case is ``(f, units)``: one call of ``f`` does ``units`` units of work (calls,
    configurations, targets). Every case runs once untimed (first-touch page faults, caches,
    compilation), then ``repeat`` rounds run every case once, one after the other, so a
    baseline and conebot see the same machine load. The spread is (max − min) / median over
    the rounds.

    Returns:
        ``{name: (median seconds per unit, relative spread)}``.
    """
    for f, _ in cases.values():
        f()
    samples: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeat):
        for name, (f, units) in cases.items():
            t0 = time.perf_counter()
            f()
            samples[name].append((time.perf_counter() - t0) / units)
    out = {}
    for name, s in samples.items():
        med = statistics.median(s)
        out[name] = (med, (max(s) - min(s)) / med)
    return out


def loop(f: Callable[[object], object], items: object) -> Callable[[], None]:
    """A case that calls ``f`` on every item (per-call costs measured over many inputs)."""

    def run() -> None:
        for it in items:  # type: ignore[attr-defined]
            f(it)

    return run
