"""The separation of the arm from K spheres for one configuration: one compiled kernel.

The SSM monitor needs, every tick, the signed distance from the arm (links 1..4 as capsules
and the cone as a sphere at the TCP) to each person. In numpy that is ~60 µs for 10 people,
nearly all of it per-call overhead on tiny arrays (frames, then a (5, K) broadcast); the
kernel below does the frame origins and the 5·K point–segment distances in one loop (~1 µs).

It evaluates exactly the formulas of :func:`~conebot.model.kinematics.joint_origins` (the
planar kernel of :mod:`conebot.model.planar`, single-configuration path) and of
:func:`~conebot.model.segment_distance.capsule_sphere_distance`, in the same order of operations, so
its results equal theirs to the last bit (tested); it is the compiled form of those two, not a
second model. numba is imported on the first call (see :mod:`conebot.model._jit`).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from conebot._validate import FloatArray
from conebot.model._jit import c_array, kernel
from conebot.model.arm import Arm


@kernel
def _separations(
    q: FloatArray, geo: FloatArray, centers: FloatArray, radii: FloatArray, out: FloatArray
) -> None:  # pragma: no cover - compiled by numba (coverage cannot see inside)
    """Fill out (K,) with min over links and cone of the signed capsule–sphere distance.

    geo = (d1, a2, a3, a4, γ, r_link1..4, r_cone).
    """
    d1, a2, a3, a4, gamma = geo[0], geo[1], geo[2], geo[3], geo[4]
    q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
    # cos_sin_scalar, tail_sums and joint_origins' single path, operation by operation
    p3 = q2 + q3 - gamma
    p4 = p3 + q4
    f1, g1 = math.cos(q1), math.sin(q1)
    f2, g2 = -math.sin(q2), math.cos(q2)
    f3, g3 = math.cos(p3), math.sin(p3)
    f4, g4 = math.cos(p4), math.sin(p4)
    r4, z4 = a4 * f4, a4 * g4
    r34, z34 = a3 * f3 + r4, a3 * g3 + z4
    r0, z0 = a2 * f2 + r34, a2 * g2 + z34
    o = np.empty((6, 3))
    o[0, 0], o[0, 1], o[0, 2] = 0.0, 0.0, 0.0
    o[1, 0], o[1, 1], o[1, 2] = 0.0, 0.0, d1
    rr, zz = r0 - r34, z0 - z34
    o[2, 0], o[2, 1], o[2, 2] = f1 * rr, g1 * rr, d1 + zz
    rr, zz = r0 - r4, z0 - z4
    o[3, 0], o[3, 1], o[3, 2] = f1 * rr, g1 * rr, d1 + zz
    o[4, 0], o[4, 1], o[4, 2] = f1 * r0, g1 * r0, d1 + z0
    o[5, 0], o[5, 1], o[5, 2] = o[4, 0], o[4, 1], o[4, 2]  # the cone: a capsule of length 0
    for k in range(centers.shape[0]):
        cx, cy, cz, rs = centers[k, 0], centers[k, 1], centers[k, 2], radii[k]
        best = math.inf
        for i in range(5):
            s, e = (i, i + 1) if i < 4 else (5, 5)  # link i + 1 joins origins i, i + 1
            ax, ay, az = o[s, 0], o[s, 1], o[s, 2]
            ux, uy, uz = o[e, 0] - ax, o[e, 1] - ay, o[e, 2] - az
            wx, wy, wz = cx - ax, cy - ay, cz - az
            uu = ux * ux + uy * uy + uz * uz
            t = (wx * ux + wy * uy + wz * uz) / (uu if uu > 0 else 1.0)
            t = min(max(t, 0.0), 1.0)
            ex, ey, ez = wx - t * ux, wy - t * uy, wz - t * uz
            d = math.sqrt(ex * ex + ey * ey + ez * ez) - geo[5 + i] - rs
            best = min(best, d)
        out[k] = best


@functools.lru_cache(maxsize=64)
def _geometry(values: tuple[float, ...]) -> FloatArray:
    """The kernel's geometry vector, built once per arm and radii (it costs ~1 µs a call)."""
    return np.array(values, dtype=np.float64)  # private: the kernel only reads it


def separation_geometry(
    arm: Arm, link_radius: tuple[float, float, float, float], cone_radius: float
) -> FloatArray:
    """The geometry vector the separation kernel reads: (d1, a2, a3, a4, γ, r_link1..4, r_cone)
    (cached; callers must not write to it)."""
    return _geometry((arm.d1, arm.a2, arm.a3, arm.a4, arm.gamma, *link_radius, cone_radius))


def arm_sphere_separations(
    arm: Arm,
    link_radius: tuple[float, float, float, float],
    cone_radius: float,
    q: FloatArray,
    centers: FloatArray,
    radii: FloatArray,
) -> FloatArray:
    """Signed distance [m] from the arm (links 1..4 and the cone) to each of K spheres, (K,).

    Inner code: inputs are trusted (finite float64, the shapes below).

    Args:
        arm: The arm.
        link_radius: Capsule radii of links 1..4 [m].
        cone_radius: Radius of the sphere around the cone at the TCP [m].
        q: One configuration (4,) [rad].
        centers: Sphere centres (K, 3) [m].
        radii: Sphere radii (K,) [m].

    Returns:
        (K,) the smallest signed distance over the five arm shapes, negative on overlap.

    Example:
        >>> from conebot import seed_arm
        >>> d = arm_sphere_separations(seed_arm(), (0.05,) * 4, 0.1, np.zeros(4),
        ...                            np.array([[3.0, 0.0, 0.0]]), np.array([0.2]))
        >>> round(float(d[0]), 6)
        1.390522
    """
    geo = separation_geometry(arm, link_radius, cone_radius)
    out = np.empty(centers.shape[0])
    _separations(c_array(q), geo, c_array(centers), c_array(radii), out)
    return out
