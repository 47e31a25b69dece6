"""Collision benchmarks against coal, the continuous check and one SSM monitor tick."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from timing import best, interleaved  # type: ignore[import-not-found]

from conebot.collision.contacts import check_collisions
from conebot.config import load_cell
from conebot.model.segment_distance import capsule_sphere_distance
from conebot.model.shapes import link_capsules
from conebot.planning import plan_order
from conebot.safety.obstacles import constant_velocity
from conebot.safety.ssm import separations


def bench_collision(quick: bool) -> list[dict[str, object]]:
    import coal

    cell = load_cell("default")
    rng = np.random.default_rng(0)
    q = rng.uniform(-math.pi, math.pi, 4)
    seg, _ = link_capsules(cell.arm, q)
    c = np.array([0.5, 0.5, 1.5])
    r_link = np.array(cell.geometry.link_radius)

    # coal: 4 capsules (transforms prepared once) against one sphere
    objs = []
    for a, b, r in zip(seg[:, 0], seg[:, 1], r_link, strict=True):
        z = b - a
        L = float(np.linalg.norm(z))
        z /= L
        x = np.cross(z, [1.0, 0, 0]) if abs(z[0]) < 0.9 else np.cross(z, [0, 1.0, 0])
        x /= np.linalg.norm(x)
        T = coal.Transform3s()
        T.setRotation(np.column_stack([x, np.cross(z, x), z]))
        T.setTranslation((a + b) / 2)
        objs.append((coal.Capsule(float(r), L), T))
    sph, Ts = coal.Sphere(0.2), coal.Transform3s()
    Ts.setTranslation(c)
    req, res = coal.DistanceRequest(), coal.DistanceResult()

    def coal_4() -> None:
        for g, T in objs:
            coal.distance(g, T, sph, Ts, req, res)

    def ours_4() -> None:
        capsule_sphere_distance(seg[:, 0], seg[:, 1], r_link, c, 0.2)

    n_call = 2000 if quick else 20000
    rows: list[dict[str, object]] = [
        {
            "name": "capsule–sphere, 4 links × 1 sphere, per call",
            "conebot_s": best(ours_4, n_call),
            "baseline_s": best(coal_4, n_call),
            "baseline": "coal.distance × 4",
        },
    ]
    N = 10_000 if quick else 100_000
    Q = rng.uniform(-math.pi, math.pi, (N, 4))
    S, _ = link_capsules(cell.arm, Q)
    C = rng.uniform(-2, 2, (N, 3))

    def ours_batch() -> None:
        capsule_sphere_distance(S[:, :, 0], S[:, :, 1], r_link, C[:, None, :], 0.2)

    def coal_loop() -> None:
        for _ in range(200):
            coal_4()

    m = interleaved({"ours": (ours_batch, N), "coal": (coal_loop, 200)}, repeat=3 if quick else 7)
    rows.append(
        {
            "name": f"capsule–sphere batched, {N:.0e} steps × 4 links, per step",
            "conebot_s": m["ours"][0],
            "baseline_s": m["coal"][0],
            "baseline": "coal.distance × 4 per step",
            "spread": f"±{m['ours'][1] / 2:.0%} / ±{m['coal'][1] / 2:.0%}",
        }
    )
    plan = plan_order(["vanilla", "chocolate", "mango"], cell)
    people = [
        constant_velocity(f"p{i}", [-3, 2 - i, 1.2], [3, 2 - i, 1.2], 0.25, 0, 40) for i in range(3)
    ]
    t_full = best(lambda: check_collisions(plan, cell, people), 1, 3)
    rows.append(
        {
            "name": "continuous check, full cycle, 3 moving spheres",
            "conebot_s": t_full,
            "baseline_s": None,
            "baseline": "target 50 ms",
        }
    )
    qd = plan.evaluate(np.array([5.0]))[0][0]
    g = cell.geometry
    r5 = np.array([*g.link_radius, g.cone_radius])

    def numpy_separations(centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """The former separations(): frames, then a (5, K) numpy broadcast."""
        seg, cone = link_capsules(cell.arm, qd)
        a, b = np.vstack([seg[:, 0], cone]), np.vstack([seg[:, 1], cone])
        D = capsule_sphere_distance(a[:, None], b[:, None], r5[:, None], centers[None], radii[None])
        return D.min(axis=0)

    def many(f: Callable[[], object], k: int = 200) -> tuple[Callable[[], None], int]:
        def run() -> None:
            for _ in range(k):
                f()

        return run, k

    for k in (10, 50):
        centers, radii = rng.uniform(-2, 2, (k, 3)), np.full(k, 0.2)
        m = interleaved(
            {
                "ours": many(lambda c=centers, r=radii: separations(cell, qd, c, r)),
                "numpy": many(lambda c=centers, r=radii: numpy_separations(c, r)),
            },
            repeat=5 if quick else 15,
        )
        rows.append(
            {
                "name": f"SSM separation, 4 links + cone × {k} spheres",
                "conebot_s": m["ours"][0],
                "baseline_s": m["numpy"][0],
                "baseline": "the former numpy broadcast (frames + (5, K) kernel)",
                "spread": f"±{m['ours'][1] / 2:.0%} / ±{m['numpy'][1] / 2:.0%}",
            }
        )
    return rows
