"""Exact signed distances, against coal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from conebot.config import default_cell
from conebot.model.distance import capsule_box, capsule_capsule, capsule_sphere, sphere_box
from conebot.model.shapes import Box, link_capsules


def _coal(g1, T1, g2, T2) -> float:  # type: ignore[no-untyped-def]
    import coal  # the caller has skipped when coal is missing

    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    return float(coal.distance(g1, T1, g2, T2, req, coal.DistanceResult()))


def _capsule(a: np.ndarray, b: np.ndarray, r: float):  # type: ignore[no-untyped-def]
    import coal  # the caller has skipped when coal is missing

    z = b - a
    L = float(np.linalg.norm(z))
    z = z / L
    x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    T = coal.Transform3s()
    T.setRotation(np.column_stack([x, np.cross(z, x), z]))
    T.setTranslation((a + b) / 2)
    return coal.Capsule(r, L), T


def _at(p: np.ndarray, R: np.ndarray | None = None):  # type: ignore[no-untyped-def]
    import coal  # the caller has skipped when coal is missing

    T = coal.Transform3s()
    T.setTranslation(p)
    if R is not None:
        T.setRotation(R)
    return T


def test_distances_agree_with_coal_on_1e5_random_cases(rng: np.random.Generator) -> None:
    coal = pytest.importorskip("coal")
    """25 000 each of capsule–sphere, capsule–capsule, capsule–box, sphere–box; about a third
    penetrating; no sign disagreement anywhere (no false positive or negative)."""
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
        cap, Tc = _capsule(a[k], b[k], r[k])
        ref["cs"][k] = _coal(cap, Tc, coal.Sphere(rs[k]), _at(c[k]))
        cap2, Tc2 = _capsule(a2[k], b2[k], r2[k])
        ref["cc"][k] = _coal(cap, Tc, cap2, Tc2)
        box = boxes[which[k]]
        bx = coal.Box(*(2 * box.half))
        Tb = _at(box.center, box.rotation)
        ref["cb"][k] = _coal(cap, Tc, bx, Tb)
        ref["sb"][k] = _coal(coal.Sphere(rs[k]), _at(c[k]), bx, Tb)
    for key in ours:
        np.testing.assert_allclose(ours[key], ref[key], atol=1e-9, err_msg=key)
        clear = np.abs(ref[key]) > 1e-9
        assert np.all((ours[key][clear] < 0) == (ref[key][clear] < 0)), key
        assert 0.05 < np.mean(ref[key] < 0) < 0.95, key  # both cases are exercised


def test_distance_only_kernel_equals_the_full_one(rng: np.random.Generator) -> None:
    from conebot.model.distance import capsule_sphere_distance

    a, b, c = rng.normal(size=(3, 5000, 3))
    r, rs = rng.uniform(0, 0.3, (2, 5000))
    b[:10] = a[:10]  # degenerate capsules (points)
    np.testing.assert_allclose(
        capsule_sphere_distance(a, b, r, c, rs), capsule_sphere(a, b, r, c, rs).distance, atol=1e-14
    )
