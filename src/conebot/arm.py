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
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from conebot.dh import DHChain, DHRow
from conebot.errors import ConfigError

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
    """

    d1: float
    a2: float
    a3: float
    a4: float
    gamma: float
    limits: JointLimits = field(default_factory=default_limits)
    name: str = "arm"
    source: str = field(default="Arm", compare=False)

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
    """The arm's DH table as a generic :class:`~conebot.dh.DHChain`."""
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


# ---------------------------------------------------------------------------------------------
# TOML loading

_ARM_FIELDS = {
    "name": "a label",
    "d1_m": "≥ 0",
    "a2_m": "> 0",
    "a3_m": "> 0",
    "a4_m": "≥ 0",
    "gamma_deg": "(-180, 180)",
    "position_min_deg": "one number or 4, finite",
    "position_max_deg": "one number or 4, finite, above position_min_deg",
    "velocity_max_deg_s": "one number or 4, > 0, inf allowed",
    "acceleration_max_deg_s2": "one number or 4, finite and > 0",
    "jerk_max_deg_s3": "one number or 4, > 0, inf allowed",
}
_REQUIRED = ("d1_m", "a2_m", "a3_m", "a4_m", "gamma_deg", "acceleration_max_deg_s2")


def reject_unknown(table: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    """Raise ConfigError naming every unknown field of a TOML table and the allowed ones."""
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(
            f"{where}: unknown field(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}"
        )


def _number(table: Mapping[str, Any], key: str, where: str) -> float:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where}.{key} = {value!r} is not a number; allowed: {_ARM_FIELDS[key]}")
    return float(value)


def _numbers(table: Mapping[str, Any], key: str, where: str, default: float) -> list[float]:
    if key not in table:
        return [default] * N_JOINTS
    value = table[key]
    values = value if isinstance(value, list) else [value]
    if len(values) == 1:
        values = values * N_JOINTS
    if len(values) != N_JOINTS or any(
        isinstance(v, bool) or not isinstance(v, (int, float)) for v in values
    ):
        raise ConfigError(f"{where}.{key} = {value!r} is invalid; allowed: {_ARM_FIELDS[key]}")
    out = [float(v) for v in values]
    if any(math.isnan(v) for v in out):
        raise ConfigError(f"{where}.{key} = {value!r} contains NaN; allowed: {_ARM_FIELDS[key]}")
    return out


def arm_from_mapping(table: Mapping[str, Any], where: str = "arm") -> Arm:
    """Build an :class:`Arm` from a TOML-style table (degrees and metres, suffixed names).

    Args:
        table: Mapping with the keys of ``[arm]`` in an arm or cell file.
        where: Location prefix used in error messages, e.g. ``"cell.toml: arm"``.

    Raises:
        ConfigError: Naming the field, the bad value and the allowed range.
    """
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table, got {table!r}")
    reject_unknown(table, list(_ARM_FIELDS), where)
    missing = [k for k in _REQUIRED if k not in table]
    if missing:
        raise ConfigError(f"{where}: missing required field(s) {', '.join(missing)}")
    geom = {k: _number(table, k, where) for k in _REQUIRED[:5]}
    rad = math.radians
    try:
        limits = JointLimits(
            position_min=tuple(map(rad, _numbers(table, "position_min_deg", where, -180.0))),
            position_max=tuple(map(rad, _numbers(table, "position_max_deg", where, 180.0))),
            velocity=tuple(map(rad, _numbers(table, "velocity_max_deg_s", where, math.inf))),
            acceleration=tuple(
                map(rad, _numbers(table, "acceleration_max_deg_s2", where, math.nan))
            ),
            jerk=tuple(map(rad, _numbers(table, "jerk_max_deg_s3", where, math.inf))),
            source=where,
        )
    except ConfigError as exc:
        raise ConfigError(
            f"{exc} (fields *_deg, *_deg_s, *_deg_s2, *_deg_s3 are in degrees)"
        ) from None
    name = table.get("name", "arm")
    if not isinstance(name, str):
        raise ConfigError(f"{where}.name = {name!r} must be a string")
    gamma_deg = geom["gamma_deg"]
    if not -180.0 < gamma_deg < 180.0:
        raise ConfigError(f"{where}.gamma_deg = {gamma_deg} is invalid; allowed: (-180, 180)")
    return Arm(
        d1=geom["d1_m"],
        a2=geom["a2_m"],
        a3=geom["a3_m"],
        a4=geom["a4_m"],
        gamma=math.radians(gamma_deg),
        limits=limits,
        name=name,
        source=where,
    )


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning I/O and syntax errors into :class:`ConfigError`."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{p}: file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a directory, expected a TOML file") from None
    except PermissionError:
        raise ConfigError(f"{p}: permission denied") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p}: not valid UTF-8 text ({exc.reason})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None


def load_arm(path: str | Path) -> Arm:
    """Load an arm from a TOML file with an ``[arm]`` table.

    Example file::

        [arm]
        name = "seed"
        d1_m = 1.0
        a2_m = 1.0
        a3_m = 1.0
        a4_m = 1.0
        gamma_deg = 45.0
        acceleration_max_deg_s2 = 10.0   # one value, or one per joint
        velocity_max_deg_s = inf         # optional, default inf
        position_min_deg = -180.0        # optional, default -180
        position_max_deg = 180.0         # optional, default 180

    Raises:
        ConfigError: Naming the file, the field, the bad value and the allowed range.
    """
    data = read_toml(path)
    if "arm" not in data:
        raise ConfigError(f"{path}: no [arm] table; expected fields {', '.join(_ARM_FIELDS)}")
    return arm_from_mapping(data["arm"], where=f"{path}: arm")
