"""Shapes of the arm and its cell: link capsules, the cone sphere, boxes and planes.

Links 1..4 are capsules between consecutive frame origins; the cone is a sphere at the TCP.
Static fixtures are oriented boxes and half-spaces (the floor); people are spheres moving
along waypoints (:class:`MovingSphere`, a person's head or hand already inflated by its
uncertainty; it exists only while its track runs). The distances between these shapes live
in :mod:`conebot.model.distance`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.arm import Arm
from conebot.model.kinematics import joint_origins

_BOX_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
BOX_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))
"""The six faces of a box as indices into :meth:`Box.vertices`, each a closed quad."""


@dataclass(frozen=True, slots=True)
class Box:
    """An oriented box.

    Attributes:
        name: Label used in reports.
        center: Centre (3,) [m].
        half: Half extents (3,) [m], > 0.
        rotation: Orientation (3, 3), box axes as columns, in the base frame.
    """

    name: str
    center: FloatArray
    half: FloatArray
    rotation: FloatArray

    def vertices(self) -> FloatArray:
        """The eight corners (8, 3) [m], in the order :data:`BOX_FACES` indexes.

        Example:
            >>> b = Box("b", np.zeros(3), np.ones(3), np.eye(3))
            >>> b.vertices()[0].tolist(), b.vertices()[-1].tolist()
            ([-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])
        """
        out: FloatArray = self.center + (_BOX_CORNERS * self.half) @ self.rotation.T
        return out


@dataclass(frozen=True, slots=True)
class Plane:
    """The half-space ``n·x ≥ offset`` is free space (the floor: n = (0, 0, 1), offset = z0)."""

    name: str
    normal: FloatArray
    offset: float


MAX_SPEED_MPS = 20.0
"""Fastest obstacle accepted [m/s]: sprinters reach 12 m/s; faster is a broken track."""
MAX_RADIUS_M = 10.0
MAX_TIME_S = 1e6
"""Waypoint times must lie within ±this [s] (11.6 days)."""
MAX_POSITION_M = 1e3


@dataclass(frozen=True, slots=True)
class MovingSphere:
    """A sphere following waypoints (times (K,), points (K, 3)), linear in between.

    Attributes:
        name: Label used in reports.
        radius: Radius [m], ≥ 0 (inflate by the measurement uncertainty beforehand).
        times: Strictly increasing waypoint times (K ≥ 1) [s].
        points: Positions at those times (K, 3) [m].
    """

    name: str
    radius: float
    times: FloatArray
    points: FloatArray

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=np.float64)
        p = np.asarray(self.points, dtype=np.float64)
        if t.ndim != 1 or t.size < 1 or p.shape != (t.size, 3):
            raise InputError(
                f"obstacle {self.name!r}: times must be (K,) and points (K, 3), got "
                f"{t.shape} and {p.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise InputError(f"obstacle {self.name!r}: times and points must be finite")
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0))
            raise InputError(
                f"obstacle {self.name!r}: times must increase strictly; t[{k + 1}] = {t[k + 1]} "
                f"follows t[{k}] = {t[k]}"
            )
        if not (math.isfinite(self.radius) and 0 <= self.radius <= MAX_RADIUS_M):
            raise InputError(
                f"obstacle {self.name!r}: radius = {self.radius} m is invalid; "
                f"allowed: 0..{MAX_RADIUS_M:g} m"
            )
        if np.max(np.abs(t)) > MAX_TIME_S or np.max(np.abs(p)) > MAX_POSITION_M:
            raise InputError(
                f"obstacle {self.name!r}: times must lie within ±{MAX_TIME_S:g} s "
                f"and points within ±{MAX_POSITION_M:g} m"
            )
        if t.size > 1:
            v = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
            if np.max(v) > MAX_SPEED_MPS:
                k = int(np.argmax(v))
                raise InputError(
                    f"obstacle {self.name!r}: speed {v[k]:.6g} m/s from t = {t[k]:g} to "
                    f"{t[k + 1]:g} s; allowed: ≤ {MAX_SPEED_MPS:g} m/s (a person, not a bullet)"
                )
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "points", p)

    @property
    def t_first(self) -> float:
        """Time of the first waypoint [s]."""
        return float(self.times[0])

    @property
    def t_last(self) -> float:
        """Time of the last waypoint [s]."""
        return float(self.times[-1])

    @property
    def max_speed(self) -> float:
        """Largest speed along the track [m/s] (piecewise constant)."""
        if self.times.size < 2:
            return 0.0
        v = np.linalg.norm(np.diff(self.points, axis=0), axis=1) / np.diff(self.times)
        return float(np.max(v))

    def active(self, t: ArrayLike) -> np.ndarray:
        """Whether the sphere exists at times t."""
        ta = np.asarray(t, dtype=np.float64)
        return np.asarray((ta >= self.times[0]) & (ta <= self.times[-1]), dtype=bool)

    def position(self, t: ArrayLike) -> FloatArray:
        """Centre at times t (...,) → (..., 3) [m] (held at the ends outside the track)."""
        ta = np.asarray(t, dtype=np.float64)
        return np.stack([np.interp(ta, self.times, self.points[:, i]) for i in range(3)], axis=-1)


def link_capsules(arm: Arm, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Capsule axes of links 1..4 and the cone centre for configurations q (..., 4).

    Returns:
        ``(segments, cone)``: segment end points (..., 4, 2, 3) [m], link i joining frame
        origins i − 1 and i, and the cone centre (the TCP) (..., 3) [m].
    """
    o = joint_origins(arm, q)  # (..., 5, 3)
    seg = np.stack([o[..., :-1, :], o[..., 1:, :]], axis=-2)
    return seg, o[..., -1, :]
