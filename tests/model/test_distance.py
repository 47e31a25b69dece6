"""Exact signed distances, against coal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conebot.config import default_cell
from conebot.model.distance import (
    capsule_box,
    capsule_capsule,
    capsule_sphere,
    closest_on_segment,
    sphere_box,
)
from conebot.model.shapes import Box, link_capsules
from tests.oracles import coal_at, coal_capsule, coal_distance


def test_distances_agree_with_coal_on_1e5_random_cases(rng: np.random.Generator) -> None:
    """25 000 each of capsule–sphere, capsule–capsule, capsule–box, sphere–box; about a third
    penetrating; no sign disagreement anywhere (no false positive or negative)."""
    coal = pytest.importorskip("coal")
    cell = default_cell()
    n = 25_000
    q = rng.uniform(-math.pi, math.pi, (n, 4))
    seg, _ = link_capsules(cell.arm, q)
    link = rng.integers(0, 4, n)
    a, b = seg[np.arange(n), link, 0], seg[np.arange(n), link, 1]
    r = rng.uniform(0.02, 0.3, n)
    c = a + rng.normal(0, 0.6, (n, 3))
    rs = rng.uniform(0.01, 0.5, n)
    a2, b2 = c, c + rng.normal(0, 0.5, (n, 3))
    r2 = rng.uniform(0.01, 0.3, n)
    ours = {
        "cs": capsule_sphere(a, b, r, c, rs).distance,
        "cc": capsule_capsule(a, b, r, a2, b2, r2).distance,
    }
    n_box = 100  # 100 random boxes, each against n / 100 capsules and spheres (vectorised)
    boxes = []
    for _ in range(n_box):
        R = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
        boxes.append(Box("b", rng.normal(0, 1.0, 3), rng.uniform(0.05, 0.6, 3), R))
    which = np.arange(n) % n_box
    ours["cb"] = np.empty(n)
    ours["sb"] = np.empty(n)
    for k, box in enumerate(boxes):
        sel = which == k
        # bring the box near its capsules so that about half the cases touch
        box = Box("b", a[sel].mean(axis=0) + rng.normal(0, 0.3, 3), box.half, box.rotation)
        boxes[k] = box
        ours["cb"][sel] = capsule_box(a[sel], b[sel], r[sel], box).distance
        ours["sb"][sel] = sphere_box(c[sel], rs[sel], box).distance
    ref = {key: np.empty(n) for key in ours}
    for k in range(n):
        cap, Tc = coal_capsule(a[k], b[k], r[k])
        ref["cs"][k] = coal_distance(cap, Tc, coal.Sphere(rs[k]), coal_at(c[k]))
        cap2, Tc2 = coal_capsule(a2[k], b2[k], r2[k])
        ref["cc"][k] = coal_distance(cap, Tc, cap2, Tc2)
        box = boxes[which[k]]
        bx = coal.Box(*(2 * box.half))
        Tb = coal_at(box.center, box.rotation)
        ref["cb"][k] = coal_distance(cap, Tc, bx, Tb)
        ref["sb"][k] = coal_distance(coal.Sphere(rs[k]), coal_at(c[k]), bx, Tb)
    for key in ours:
        np.testing.assert_allclose(ours[key], ref[key], atol=1e-9, err_msg=key)
        clear = np.abs(ref[key]) > 1e-9
        assert np.all((ours[key][clear] < 0) == (ref[key][clear] < 0)), key
        assert 0.05 < np.mean(ref[key] < 0) < 0.95, key  # both cases are exercised


def test_distance_only_kernel_equals_the_full_one(rng: np.random.Generator) -> None:
    from conebot.model.segment_distance import capsule_sphere_distance

    a, b, c = rng.normal(size=(3, 5000, 3))
    r, rs = rng.uniform(0, 0.3, (2, 5000))
    b[:10] = a[:10]  # degenerate capsules (points)
    np.testing.assert_allclose(
        capsule_sphere_distance(a, b, r, c, rs), capsule_sphere(a, b, r, c, rs).distance, atol=1e-14
    )


def test_capsule_box_distance_is_capsule_box_bit_for_bit(rng: np.random.Generator) -> None:
    """The distance-only capsule–box (the contact check's), one box or several searched
    together, is the full kernel's distance to the last bit, outside and inside. (Batches
    against batches: numpy's matmul takes another BLAS path for one row, so a lone row can
    differ from a batched one in the last bit, in either kernel.)"""
    from conebot.model.distance import capsule_box_distance

    boxes = [
        Box(
            f"b{k}",
            rng.normal(0, 0.3, 3),
            rng.uniform(0.02, 0.3, 3),
            Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix(),
        )
        for k in range(3)
    ]
    a, b = rng.normal(0, 0.5, (2, 4000, 3))
    r = rng.uniform(0, 0.1, 4000)
    b[:20] = a[:20]  # points
    a[20:200] = boxes[0].center + rng.normal(0, 0.05, (180, 3))  # ends inside the first box
    which = rng.integers(0, 3, 4000)
    several = capsule_box_distance(a, b, r, boxes, which)
    assert (several < 0).sum() > 20 and (several > 0).sum() > 1000
    for k, box in enumerate(boxes):
        sel = which == k
        assert np.array_equal(capsule_box_distance(a[sel], b[sel], r[sel], box), several[sel])
        assert np.array_equal(capsule_box(a[sel], b[sel], r[sel], box).distance, several[sel])


@pytest.mark.parametrize(
    ("a_shape", "c_shape", "r_shape"),
    [
        ((50, 4, 3), (50, 1, 3), (4,)),
        ((50, 3), (50, 3), ()),
        ((4, 3), (50, 1, 3), (4,)),
        ((1, 7, 3), (50, 1, 3), (50, 7)),
        ((50, 2, 3, 3), (3, 3), ()),
    ],
)
def test_chunked_capsule_sphere_distance_is_the_one_piece_result(
    monkeypatch: pytest.MonkeyPatch,
    a_shape: tuple[int, ...],
    c_shape: tuple[int, ...],
    r_shape: tuple[int, ...],
) -> None:
    import conebot.model.segment_distance as dist

    rng = np.random.default_rng(5)
    a, b = rng.uniform(-1, 1, a_shape), rng.uniform(-1, 1, a_shape)
    c, r = rng.uniform(-1, 1, c_shape), rng.uniform(0, 0.3, r_shape)
    b[..., 0, :] = a[..., 0, :]  # some degenerate capsules (spheres)
    whole = dist.capsule_sphere_distance(a, b, r, c, 0.1)
    monkeypatch.setattr(dist, "DISTANCE_CHUNK", 7)  # many ragged chunks
    np.testing.assert_array_equal(dist.capsule_sphere_distance(a, b, r, c, 0.1), whole)
    ref = np.linalg.norm(c - closest_on_segment(c, a, b)[1], axis=-1) - r - 0.1
    np.testing.assert_allclose(whole, ref, rtol=0, atol=1e-15)
