"""The conebot arm: a 4-DOF RRRR arm holding a cone, as frozen data in SI units.

DH table (Spong, ``A = Rz(θ)·Tz(d)·Tx(a)·Rx(α)``):

====  ====  =====  ====  ==============
link  a     α      d     θ
====  ====  =====  ====  ==============
1     0     +90°   d1    q1
2     a2    0      0     q2 + 90°
3     a3    0      0     q3 − 90° − γ
4     a4    0      0     q4
====  ====  =====  ====  ==============
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from conebot.errors import ConfigError
from conebot.model.dh import DHChain, DHRow
from conebot.model.inertia import Dynamics

N_JOINTS = 4
SEED_ACCELERATION_DEG_S2 = 10.0
"""The paper's full-cycle joint acceleration bound [deg/s²]."""


def _tuple4(values: Sequence[float] | float, name: str, where: str) -> tuple[float, ...]:
    if isinstance(values, (int, float)):
        values = [float(values)] * N_JOINTS
    vals = tuple(float(v) for v in values)
    if len(vals) != N_JOINTS:
        raise ConfigError(
            f"{where}: {name} must have {N_JOINTS} values (one per joint), got {len(vals)}"
        )
    return vals


@dataclass(frozen=True, slots=True)
class JointLimits:
    """Per-joint limits, SI units. Velocity and jerk may be ``inf`` (unbounded).

    Attributes:
        position_min: Lower position limits [rad], 4 values.
        position_max: Upper position limits [rad], 4 values.
        velocity: Velocity bounds [rad/s], > 0, ``inf`` allowed.
        acceleration: Acceleration bounds [rad/s²], finite and > 0.
        jerk: Jerk bounds [rad/s³], > 0, ``inf`` allowed.
    """

    position_min: tuple[float, ...]
    position_max: tuple[float, ...]
    velocity: tuple[float, ...]
    acceleration: tuple[float, ...]
    jerk: tuple[float, ...]
    source: str = field(default="JointLimits", compare=False)

    def __post_init__(self) -> None:
        where = self.source
        for name in ("position_min", "position_max", "velocity", "acceleration", "jerk"):
            object.__setattr__(self, name, _tuple4(getattr(self, name), name, where))
        for j in range(N_JOINTS):
            lo, hi = self.position_min[j], self.position_max[j]
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise ConfigError(
                    f"{where}: position limits of joint {j + 1} must be finite, got [{lo}, {hi}]"
                )
            if not lo < hi:
                raise ConfigError(
                    f"{where}: position_min of joint {j + 1} ({lo}) must be below "
                    f"position_max ({hi})"
                )
            for name, allow_inf in (("velocity", True), ("acceleration", False), ("jerk", True)):
                v = getattr(self, name)[j]
                if math.isnan(v) or v <= 0 or (not allow_inf and math.isinf(v)):
                    allowed = "> 0 (inf allowed)" if allow_inf else "finite and > 0"
                    raise ConfigError(
                        f"{where}: {name} of joint {j + 1} = {v} is invalid; allowed: {allowed}"
                    )

    def within(self, q: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Boolean mask (...,) saying whether each configuration q (..., 4) is within limits."""
        lo = np.asarray(self.position_min) - tol
        hi = np.asarray(self.position_max) + tol
        return np.asarray(np.all((q >= lo) & (q <= hi), axis=-1), dtype=bool)


def default_limits(acceleration_deg_s2: float = SEED_ACCELERATION_DEG_S2) -> JointLimits:
    """±π position limits, unbounded velocity and jerk, the given acceleration bound."""
    return JointLimits(
        position_min=(-math.pi,) * N_JOINTS,
        position_max=(math.pi,) * N_JOINTS,
        velocity=(math.inf,) * N_JOINTS,
        acceleration=(math.radians(acceleration_deg_s2),) * N_JOINTS,
        jerk=(math.inf,) * N_JOINTS,
    )


@dataclass(frozen=True, slots=True)
class Arm:
    """The 4-DOF RRRR cone-holding arm.

    Attributes:
        d1: Shoulder height above the base frame [m], ≥ 0.
        a2: Upper-arm length [m], > 0.
        a3: Forearm length [m], > 0.
        a4: Cone-holder (link 4) length [m], ≥ 0.
        gamma: Elbow offset γ [rad], |γ| < π.
        limits: Per-joint limits.
        name: A label for reports.
        dynamics: Masses, inertias, motors and payload (:mod:`conebot.model.inertia`), or
            None for a purely kinematic arm.
    """

    d1: float
    a2: float
    a3: float
    a4: float
    gamma: float
    limits: JointLimits = field(default_factory=default_limits)
    name: str = "arm"
    source: str = field(default="Arm", compare=False)
    dynamics: Dynamics | None = None

    def __post_init__(self) -> None:
        checks = (
            ("d1", self.d1, 0.0, False),
            ("a2", self.a2, 0.0, True),
            ("a3", self.a3, 0.0, True),
            ("a4", self.a4, 0.0, False),
        )
        for name, value, lo, strict in checks:
            ok = math.isfinite(value) and (value > lo if strict else value >= lo)
            if not ok:
                rel = ">" if strict else "≥"
                raise ConfigError(f"{self.source}: {name} = {value} m is invalid; allowed: {rel} 0")
        if not (math.isfinite(self.gamma) and abs(self.gamma) < math.pi):
            raise ConfigError(
                f"{self.source}: gamma = {self.gamma} rad is invalid; allowed: |gamma| < pi"
            )

    @property
    def reach(self) -> float:
        """Largest distance from joint 2 to the wrist (origin of frame 3) [m]: a2 + a3."""
        return self.a2 + self.a3


def dh_chain(arm: Arm) -> DHChain:
    """The arm's DH table as a generic :class:`~conebot.model.dh.DHChain`."""
    return DHChain(
        (
            DHRow(a=0.0, alpha=math.pi / 2, d=arm.d1, theta=0.0),
            DHRow(a=arm.a2, alpha=0.0, d=0.0, theta=math.pi / 2),
            DHRow(a=arm.a3, alpha=0.0, d=0.0, theta=-math.pi / 2 - arm.gamma),
            DHRow(a=arm.a4, alpha=0.0, d=0.0, theta=0.0),
        )
    )


def seed_arm() -> Arm:
    """The paper's arm: d1 = a2 = a3 = a4 = 1 m, γ = π/4, 10 °/s² on every joint.

    Example:
        >>> arm = seed_arm()
        >>> round(arm.gamma, 6)
        0.785398
    """
    return Arm(d1=1.0, a2=1.0, a3=1.0, a4=1.0, gamma=math.pi / 4, name="seed")
