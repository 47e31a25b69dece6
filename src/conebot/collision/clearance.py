"""What each pair of the contact check must keep: the cell's clearance to its fixtures,
relaxed near a station (:class:`Clearance`), as a function of time and pair (:func:`need_of`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.pairs import Pair
from conebot.errors import InputError

__all__ = ["Clearance", "need_of"]


@dataclass(frozen=True, slots=True)
class Clearance:
    """Distances each pair must keep, instead of 0 (contact).

    Attributes:
        fixtures_m: What every link and the cone must keep from every box and the floor [m].
        relaxed: ``(t0, t1, fixture, distance_m)``: between t0 and t1 (open interval) the pairs
            with that fixture need only ``distance_m`` (a station's allowance, at most
            ``fixtures_m``).

    Raises:
        InputError: fixtures_m not finite and ≥ 0, or an allowance outside 0..fixtures_m (the
            check's certificate takes a window's need as a relaxation; a stricter one could
            be missed just inside the window).
    """

    fixtures_m: float
    relaxed: tuple[tuple[float, float, str, float], ...] = ()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.fixtures_m) and self.fixtures_m >= 0):
            raise InputError.invalid("fixtures_m", self.fixtures_m, "finite, ≥ 0 [m]", "Clearance")
        for r in self.relaxed:  # the check's certificate assumes a need never rises in a window
            if not (math.isfinite(r[3]) and 0 <= r[3] <= self.fixtures_m):
                raise InputError.invalid(
                    "relaxed distance_m",
                    r[3],
                    f"0..fixtures_m ({self.fixtures_m:g}) [m]: an "
                    "allowance relaxes, never tightens",
                    "Clearance",
                )

    def at(self, fixture: str, t: float) -> float:
        """What a shape must keep from this fixture at time t [m]: where windows for the same
        fixture overlap, the last one's (as the check applies them, :func:`need_of`)."""
        out = self.fixtures_m
        for t0, t1, name, value in self.relaxed:
            if name == fixture and t0 < t < t1:
                out = value
        return out


def need_of(pairs: Sequence[Pair], clearance: Clearance | None) -> Callable[..., FloatArray]:
    """need(t (m,), cols (m,) or (n,)) → the distance each (time, pair) must keep [m]."""
    fixture = np.array([p.kind in ("box", "floor") for p in pairs])
    base = np.where(fixture, clearance.fixtures_m if clearance else 0.0, 0.0)
    names = np.array([p.obstacle for p in pairs])
    relaxed = clearance.relaxed if clearance else ()

    def need(t: FloatArray, cols: np.ndarray) -> FloatArray:
        out: FloatArray = np.array(base[cols], dtype=np.float64)
        for t0, t1, name, value in relaxed:
            hit = (names[cols] == name) & fixture[cols] & (t > t0) & (t < t1)
            out = np.where(hit, value, out)
        return out

    return need
