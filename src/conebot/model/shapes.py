"""Shapes of the arm and its cell: link capsules, the cone sphere, boxes and planes.

Links 1..4 are capsules between consecutive frame origins; the cone is a sphere at the TCP.
Static fixtures are oriented boxes and half-spaces (the floor). The distances between these
shapes live in :mod:`conebot.safety.distance`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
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


def link_capsules(arm: Arm, q: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Capsule axes of links 1..4 and the cone centre for configurations q (..., 4).

    Returns:
        ``(segments, cone)``: segment end points (..., 4, 2, 3) [m], link i joining frame
        origins i − 1 and i, and the cone centre (the TCP) (..., 3) [m].
    """
    o = joint_origins(arm, q)  # (..., 5, 3)
    seg = np.stack([o[..., :-1, :], o[..., 1:, :]], axis=-2)
    return seg, o[..., -1, :]
