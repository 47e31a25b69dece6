"""The arm's inertial model: link masses and inertias, motors, and the cone payload, in SI.

Every link i is a rigid body attached to DH frame i (see :mod:`conebot.model.arm`); its centre
of mass and its inertia about that centre are given in frame i's axes. Where a file gives no
mass, centre or inertia, :func:`capsule_link` derives them from the link's collision capsule
(the segment from frame origin i − 1 to i, in frame i: ``(0, −d1, 0)`` → 0 for link 1,
``(−a_i, 0, 0)`` → 0 for links 2–4) as a solid capsule of uniform density.

Each joint has a motor: a torque limit at the joint, optionally a gear ratio G and a rotor
inertia J_r (``G²·J_r`` more inertia, MuJoCo's ``armature``) and friction
``τ_friction = b·q̇ + τ_c·sign(q̇)`` [N·m].

The payload is the cone: its empty mass, plus one portion per dispensed flavor, so it grows as
the order is served. It is a uniform solid sphere of ``radius`` centred at ``com`` in frame 4
(frame 4's y axis points up when the cone is level, so ``(0, h, 0)`` is h above the TCP)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConfigError

N_LINKS = 4
GRAVITY_MPS2 = 9.80665
"""Standard gravity [m/s²], acting along −z of the base frame."""
DEFAULT_DENSITY_KG_M3 = 400.0
"""Effective density of a link capsule when a file gives no mass [kg/m³]: a hollow
aluminium tube with a 2 mm wall fills roughly a seventh of its capsule (2700 kg/m³ · 1/7),
plus cabling — about 400 kg/m³ over the solid capsule."""
DEFAULT_PAYLOAD_RADIUS_M = 0.03
"""Radius of the payload sphere when none is given [m]: a filled cone's swirl."""


def _finite(values: tuple[float, ...]) -> bool:
    return all(math.isfinite(v) for v in values)


@dataclass(frozen=True, slots=True)
class LinkInertia:
    """One link's rigid body.

    Attributes:
        mass: Mass [kg], > 0.
        com: Centre of mass (3,) in the link's DH frame [m].
        inertia: Inertia about the centre of mass in the link's DH frame axes, as
            ``(ixx, iyy, izz, ixy, ixz, iyz)`` [kg·m²]; positive definite and physically
            realisable (each principal moment at most the sum of the other two).
        source: Where it came from, for messages.
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]
    source: str = field(default="LinkInertia", compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise ConfigError.invalid("mass", self.mass, "finite and > 0 [kg]", self.source)
        if len(self.com) != 3 or not _finite(self.com):
            raise ConfigError.invalid("com", self.com, "3 finite numbers [m]", self.source)
        if len(self.inertia) != 6 or not _finite(self.inertia):
            raise ConfigError.invalid(
                "inertia", self.inertia, "6 finite numbers [kg·m²]", self.source
            )
        check_inertia(self.matrix, self.inertia, self.source)

    @property
    def matrix(self) -> FloatArray:
        """The inertia about the centre of mass as a symmetric (3, 3) matrix [kg·m²]."""
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


INERTIA_RTOL = 1e-9
"""Relative slack on the triangle inequality of principal moments (a thin rod reaches it)."""


def check_inertia(matrix: FloatArray, written: object, where: str, name: str = "inertia") -> None:
    """Refuse an inertia that is not positive definite or not physically realisable.

    Raises:
        ConfigError: Naming ``where.name`` and the value as written.
    """
    moments = np.linalg.eigvalsh(matrix)
    if not moments[0] > 0:
        raise ConfigError.invalid(
            name,
            written,
            "a positive definite inertia [kg·m²]",
            where,
            why=f"not positive definite (principal moments "
            f"{', '.join(f'{m:.4g}' for m in moments)})",
        )
    if moments[2] > (moments[0] + moments[1]) * (1 + INERTIA_RTOL):
        raise ConfigError.invalid(
            name,
            written,
            "principal moments with I3 ≤ I1 + I2",
            where,
            why="not physically realisable",
        )


@dataclass(frozen=True, slots=True)
class Motor:
    """One joint's motor, seen at the joint.

    Attributes:
        torque_max: Largest joint torque the motor gives [N·m], > 0 (the peak, after gear).
        gear_ratio: Motor turns per joint turn, > 0.
        rotor_inertia: Rotor inertia on the motor side [kg·m²], ≥ 0.
        viscous: Viscous friction at the joint [N·m·s/rad], ≥ 0.
        coulomb: Coulomb friction at the joint [N·m], ≥ 0.
        source: Where it came from, for messages.
    """

    torque_max: float
    gear_ratio: float = 1.0
    rotor_inertia: float = 0.0
    viscous: float = 0.0
    coulomb: float = 0.0
    source: str = field(default="Motor", compare=False)

    def __post_init__(self) -> None:
        for name, strict, unit in (
            ("torque_max", True, "N·m"),
            ("gear_ratio", True, ""),
            ("rotor_inertia", False, "kg·m²"),
            ("viscous", False, "N·m·s/rad"),
            ("coulomb", False, "N·m"),
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and (v > 0 if strict else v >= 0)):
                rel = "> 0" if strict else "≥ 0"
                raise ConfigError.invalid(
                    name, v, f"finite and {rel} [{unit}]".replace(" []", ""), self.source
                )

    @property
    def armature(self) -> float:
        """Reflected rotor inertia at the joint, G²·J_r [kg·m²]."""
        return self.gear_ratio**2 * self.rotor_inertia


@dataclass(frozen=True, slots=True)
class Payload:
    """The cone and what is dispensed into it.

    Attributes:
        cone_mass: The empty cone [kg], ≥ 0.
        portion_mass: Mass of one portion of any flavor not named in ``portions`` [kg], ≥ 0.
        portions: ``(flavor, kg)`` pairs for flavors whose portion differs.
        com: Centre of the payload in frame 4 (3,) [m].
        radius: Radius of the solid sphere standing for the payload [m], > 0.
        source: Where it came from, for messages.
    """

    cone_mass: float = 0.0
    portion_mass: float = 0.0
    portions: tuple[tuple[str, float], ...] = ()
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = DEFAULT_PAYLOAD_RADIUS_M
    source: str = field(default="Payload", compare=False)

    def __post_init__(self) -> None:
        for name in ("cone_mass", "portion_mass"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError.invalid(name, v, "finite and ≥ 0 [kg]", self.source)
        for flavor, kg in self.portions:
            if not (math.isfinite(kg) and kg >= 0):
                raise ConfigError.invalid(
                    f"portions.{flavor}", kg, "finite and ≥ 0 [kg]", self.source
                )
        if len(self.com) != 3 or not _finite(self.com):
            raise ConfigError.invalid("com", self.com, "3 finite numbers [m]", self.source)
        if not (math.isfinite(self.radius) and self.radius > 0):
            raise ConfigError.invalid("radius", self.radius, "finite and > 0 [m]", self.source)

    def portion(self, flavor: str) -> float:
        """The mass of one portion of ``flavor`` [kg]."""
        return dict(self.portions).get(flavor, self.portion_mass)

    def full(self, order: tuple[str, ...]) -> float:
        """The payload once every flavor of ``order`` is in the cone [kg]."""
        return self.cone_mass + sum(self.portion(f) for f in order)


@dataclass(frozen=True, slots=True)
class Dynamics:
    """The inertial model of an arm: four links, four motors, the payload.

    Attributes:
        links: Links 1..4.
        motors: Motors of joints 1..4.
        payload: The cone payload.
        gravity: Gravitational acceleration in the base frame (3,) [m/s²].
    """

    links: tuple[LinkInertia, LinkInertia, LinkInertia, LinkInertia]
    motors: tuple[Motor, Motor, Motor, Motor]
    payload: Payload = field(default_factory=Payload)
    gravity: tuple[float, float, float] = (0.0, 0.0, -GRAVITY_MPS2)

    @property
    def torque_max(self) -> FloatArray:
        """Motor torque limits (4,) [N·m]."""
        return np.array([m.torque_max for m in self.motors])


def capsule_axis(i: int, d1: float, a: float) -> FloatArray:
    """The far end of link i's capsule in frame i (the near end is the origin) [m] (3,).

    Link 1 joins the base origin, ``(0, −d1, 0)`` in frame 1, to frame 1's origin; links 2–4
    join ``(−a_i, 0, 0)`` to their frame's origin.
    """
    return np.array([0.0, -d1, 0.0]) if i == 0 else np.array([-a, 0.0, 0.0])


def capsule_mass_properties(
    length: float, radius: float, density: float
) -> tuple[float, float, float]:
    """Mass [kg] and moments about the centre [kg·m²] of a solid capsule along its axis.

    A cylinder of length L and two hemispheres of radius r: returns ``(m, I_axial, I_transverse)``
    (the standard closed form, e.g. the one MuJoCo and ODE use).

    Example:
        >>> m, ia, it = capsule_mass_properties(0.0, 1.0, 3 / (4 * math.pi))   # a unit sphere
        >>> round(m, 12), round(ia, 12), round(it, 12)
        (1.0, 0.4, 0.4)
    """
    r, L = radius, length
    m_c = density * math.pi * r * r * L
    m_h = density * 2.0 * math.pi * r**3 / 3.0  # one hemisphere
    i_axial = m_c * r * r / 2.0 + 2.0 * m_h * 2.0 * r * r / 5.0
    i_trans = m_c * (L * L / 12.0 + r * r / 4.0) + 2.0 * m_h * (
        2.0 * r * r / 5.0 + L * L / 4.0 + 3.0 * L * r / 8.0
    )
    return m_c + 2.0 * m_h, i_axial, i_trans


def capsule_link(
    i: int,
    d1: float,
    a: float,
    radius: float,
    density: float,
    mass: float | None = None,
    source: str = "LinkInertia",
) -> LinkInertia:
    """Link i's body as a solid capsule of ``radius`` along its axis (index i from 0).

    With ``mass`` given the capsule's inertia is scaled to that mass (uniform density);
    otherwise the mass is ``density`` × the capsule's volume. The centre of mass is the
    capsule's centre.
    """
    end = capsule_axis(i, d1, a)
    L = float(np.linalg.norm(end))
    m, ia, it = capsule_mass_properties(L, radius, density)
    scale = 1.0 if mass is None else mass / m
    axial = 1 if i == 0 else 0  # link 1 runs along y1, the others along x
    diag = [it * scale] * 3
    diag[axial] = ia * scale
    com = end / 2.0
    return LinkInertia(
        m if mass is None else mass,
        (float(com[0]), float(com[1]), float(com[2])),
        (diag[0], diag[1], diag[2], 0.0, 0.0, 0.0),
        source,
    )
