"""Shapes: link capsules end at the frame origins; box vertices lie on the box."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from conebot import Arm, frames
from conebot.model.shapes import BOX_FACES, Box, link_capsules


def test_link_capsules_join_consecutive_frame_origins(
    odd_arm: Arm, rng: np.random.Generator
) -> None:
    q = rng.uniform(-3, 3, (6, 4))
    seg, cone = link_capsules(odd_arm, q)
    o = frames(odd_arm, q)[..., :3, 3]
    np.testing.assert_allclose(seg[:, :, 0], o[:, :-1], atol=1e-14)
    np.testing.assert_allclose(seg[:, :, 1], o[:, 1:], atol=1e-14)
    np.testing.assert_allclose(cone, o[:, -1], atol=1e-14)


def test_box_vertices_are_the_corners_and_faces_are_planar(rng: np.random.Generator) -> None:
    R = Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_matrix()
    b = Box("b", np.array([0.5, -0.2, 1.0]), np.array([0.1, 0.2, 0.3]), R)
    v = b.vertices()
    local = (v - b.center) @ R
    np.testing.assert_allclose(np.abs(local), np.broadcast_to(b.half, (8, 3)), atol=1e-14)
    assert len({tuple(np.sign(r)) for r in local}) == 8  # eight distinct corners
    for face in BOX_FACES:  # each face: its 4 corners share one local coordinate
        pts = local[list(face)]
        assert any(np.allclose(pts[:, k], pts[0, k]) for k in range(3))
