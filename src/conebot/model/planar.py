"""The planar kernel: every formula of the arm reduces to sums in its vertical plane.

Joint 1 turns the arm's vertical plane to the direction (cos q1, sin q1); links 2–4 move in
that plane. Their absolute angles above the horizontal are

    φ2 = q2 + π/2,   φ3 = q2 + q3 − γ,   φ4 = q2 + q3 + q4 − γ  (the pitch of link 4),

and every frame origin is ``(c1·ρ, s1·ρ, d1 + h)`` with ρ, h the sums ``Σ a_k cos φ_k`` and
``Σ a_k sin φ_k`` over the links up to it. This module holds those formulas once: the link
angles, their cosines and sines (batched or scalar), the tail sums, the link-4 pitch and its
inverse (the level cone), and angle wrapping. Everything else calls them.

The kernels use only arithmetic on their arguments, so they work on floats (fast single
calls) and on arrays alike.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, overload

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray

if TYPE_CHECKING:
    from conebot.model.arm import Arm

TWO_PI = 2.0 * math.pi


@overload
def wrap_angle(x: float) -> float: ...
@overload
def wrap_angle(x: ArrayLike) -> FloatArray: ...
def wrap_angle(x: ArrayLike | float) -> FloatArray | float:
    """Wrap angles to (−π, π]; a Python float gives a float, anything else an array.

    Example:
        >>> wrap_angle(3 * math.pi / 2)
        -1.5707963267948966
    """
    if isinstance(x, (float, int)):
        xf = float(x)
        if -math.pi < xf <= math.pi:
            return xf
        w = xf - TWO_PI * round(xf / TWO_PI)
        return w + TWO_PI if w <= -math.pi else w
    xa = np.asarray(x, dtype=np.float64)
    wa = xa - TWO_PI * np.rint(xa / TWO_PI)  # rint is SIMD; np.mod is ~5x slower
    out: FloatArray = np.where(wa <= -np.pi, wa + TWO_PI, wa)
    return out


@overload
def pitch(arm: Arm, q2: float, q3: float, q4: float) -> float: ...
@overload
def pitch(arm: Arm, q2: FloatArray, q3: FloatArray, q4: FloatArray) -> FloatArray: ...
def pitch(
    arm: Arm, q2: FloatArray | float, q3: FloatArray | float, q4: FloatArray | float
) -> FloatArray | float:
    """Absolute pitch φ4 = q2 + q3 + q4 − γ of link 4 [rad], not wrapped; 0 is level."""
    return q2 + q3 + q4 - arm.gamma


@overload
def level_q4(arm: Arm, q2: float, q3: float) -> float: ...
@overload
def level_q4(arm: Arm, q2: ArrayLike, q3: ArrayLike) -> FloatArray: ...
def level_q4(arm: Arm, q2: ArrayLike | float, q3: ArrayLike | float) -> FloatArray | float:
    """Joint 4 angle that keeps link 4 (and the cone) level: ``q4 = γ − q2 − q3``.

    The one place the level relation lives: the inverse of :func:`pitch` = 0. (The paper's
    ``π/2 − γ − q2 − q3`` agrees only for γ = π/4.)

    Example:
        >>> from conebot import seed_arm
        >>> level_q4(seed_arm(), 0.0, 0.0)
        0.7853981633974483
    """
    if isinstance(q2, (float, int)) and isinstance(q3, (float, int)):
        return arm.gamma - q2 - q3
    out: FloatArray = arm.gamma - np.asarray(q2, dtype=np.float64) - np.asarray(q3, np.float64)
    return out


def sincos(x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(cos x, sin x) from one half-angle tangent: ``t = tan(x/2)``.

    ``cos x = 2/(1 + t²) − 1`` and ``sin x = t · 2/(1 + t²)``. numpy vectorises ``tan`` for
    float64 with SIMD but not ``sin``/``cos`` (on this project's CI machine one tan costs
    ~3 ns against ~20 ns each for sin and cos), so this is ~5× faster for large batches.
    Accurate to a few ulp (tested against np.cos/np.sin): at x = π, t ≈ 1.6e16 and the forms
    still give (−1, 1.2e−16); t never overflows because |tan| of a double stays below ~1e17.
    """
    t = np.tan(0.5 * x)
    k = 2.0 / (1.0 + t * t)
    return k - 1.0, t * k


def cos_sin(arm: Arm, q: FloatArray) -> tuple[FloatArray, ...]:
    """(c1, s1, cos φ2, sin φ2, cos φ3, sin φ3, cos φ4, sin φ4) for a batch q (..., 4)."""
    q2 = q[..., 1]
    p3 = q2 + q[..., 2] - arm.gamma
    c1, s1 = sincos(q[..., 0])
    cq2, sq2 = sincos(q2)
    c3, s3 = sincos(p3)
    c4, s4 = sincos(p3 + q[..., 3])
    return (c1, s1, -sq2, cq2, c3, s3, c4, s4)


def cos_sin_scalar(arm: Arm, q1: float, q2: float, q3: float, q4: float) -> tuple[float, ...]:
    """:func:`cos_sin` for one configuration in plain floats (~20× less overhead)."""
    p3 = q2 + q3 - arm.gamma
    p4 = p3 + q4
    return (
        math.cos(q1),
        math.sin(q1),
        -math.sin(q2),
        math.cos(q2),
        math.cos(p3),
        math.sin(p3),
        math.cos(p4),
        math.sin(p4),
    )


@overload
def tail_sums(
    arm: Arm, c2: float, s2: float, c3: float, s3: float, c4: float, s4: float
) -> tuple[float, ...]: ...
@overload
def tail_sums(
    arm: Arm,
    c2: FloatArray,
    s2: FloatArray,
    c3: FloatArray,
    s3: FloatArray,
    c4: FloatArray,
    s4: FloatArray,
) -> tuple[FloatArray, ...]: ...
def tail_sums(
    arm: Arm,
    c2: FloatArray | float,
    s2: FloatArray | float,
    c3: FloatArray | float,
    s3: FloatArray | float,
    c4: FloatArray | float,
    s4: FloatArray | float,
) -> tuple[FloatArray | float, ...]:
    """Planar offsets from joints 2, 3 and 4 to the TCP: ``(ρ, ρ34, ρ4, h, h34, h4)`` [m].

    ``ρ = a2·cos φ2 + ρ34``, ``ρ34 = a3·cos φ3 + ρ4``, ``ρ4 = a4·cos φ4`` (radial) and the
    same with sines for the heights, measured from joint 2 (the TCP is at z = d1 + h). The
    TCP's radial and vertical coordinates are (ρ, d1 + h); the Jacobian's columns for joints
    2, 3, 4 are made of (ρ, h), (ρ34, h34) and (ρ4, h4).
    """
    r4, h4 = arm.a4 * c4, arm.a4 * s4
    r34, h34 = arm.a3 * c3 + r4, arm.a3 * s3 + h4
    return arm.a2 * c2 + r34, r34, r4, arm.a2 * s2 + h34, h34, h4
