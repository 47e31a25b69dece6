"""The compiled arm–spheres separation against the numpy formulas it compiles (bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.model.segment_distance import capsule_sphere_distance
from conebot.model.separation import arm_sphere_separations
from conebot.model.shapes import link_capsules


def _numpy_separations(cell, q, centers, radii):  # type: ignore[no-untyped-def]
    """What safety.ssm.separations computed before the kernel: frames, then a (5, K) broadcast."""
    seg, cone = link_capsules(cell.arm, q)
    g = cell.geometry
    a = np.vstack([seg[:, 0], cone])  # the cone is a capsule of length 0
    b = np.vstack([seg[:, 1], cone])
    r = np.array([*g.link_radius, g.cone_radius])
    D = capsule_sphere_distance(a[:, None], b[:, None], r[:, None], centers[None], radii[None])
    return D.min(axis=0)


@pytest.mark.parametrize("cell_name", ["default", "compact"])
def test_kernel_equals_the_numpy_formulas_bit_for_bit(cell_name: str) -> None:
    cell = load_cell(cell_name)
    g = cell.geometry
    rng = np.random.default_rng(12)
    for k in (0, 1, 10, 50):
        for _ in range(200):
            q = rng.uniform(-4, 4, 4)
            centers = rng.uniform(-2.5, 2.5, (k, 3))
            radii = rng.uniform(0.0, 0.4, k)
            got = arm_sphere_separations(cell.arm, g.link_radius, g.cone_radius, q, centers, radii)
            np.testing.assert_array_equal(got, _numpy_separations(cell, q, centers, radii))


def test_spheres_on_the_links_and_at_the_cone_overlap() -> None:
    cell = load_cell("default")
    g = cell.geometry
    q = np.array([0.3, -0.2, 0.4, 0.1])
    seg, cone = link_capsules(cell.arm, q)
    mids = np.vstack([0.5 * (seg[:, 0] + seg[:, 1]), cone])
    d = arm_sphere_separations(cell.arm, g.link_radius, g.cone_radius, q, mids, np.zeros(5))
    # a centre on a link's axis is inside that capsule by at least its radius
    assert np.all(d <= -np.array([*g.link_radius, g.cone_radius]) + 1e-12)
