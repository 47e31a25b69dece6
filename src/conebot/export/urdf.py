"""The arm, and the whole cell, as URDF: inertials, limits, collision and visual geometry.

:func:`urdf` writes the arm: links with inertials and capsule collision geometry (URDF has no
capsule: a cylinder and two spheres), each with a ``<visual>`` twin, limited joints ``joint1``
… ``joint4``, links ``base_link``, ``link1`` … ``link4``, ``tcp`` and ``cone``; bodies follow
:mod:`conebot.export.frames`. Unbounded velocity limits are written as 10⁶ rad/s; acceleration
and jerk limits go to MoveIt's ``joint_limits.yaml`` (:mod:`conebot.export.ros2_control`).
:func:`cell_urdf` writes the cell's robot description: the arm on a root link ``world``, every
box of the cell as a link fixed to it, the floor as a box under its plane as wide as the reach
plus :data:`FLOOR_MARGIN_M` (so that it is conebot's half-space wherever the arm can be), and
the ``<ros2_control>`` block of ros2_control's mock hardware.

Names, geometry and limits in full: ``docs/ros.md``, "The robot description".
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from conebot._files import atomic_path
from conebot._validate import MAX_MAGNITUDE, FloatArray
from conebot.dynamics.rnea import require_dynamics
from conebot.errors import InputError
from conebot.export.frames import (
    CONE_RGBA,
    FIXTURE_RGBA,
    FLOOR_RGBA,
    JOINT_NAMES,
    LINK_NAMES,
    LINK_RGBA,
    body_frames,
    capsule_ends,
    link_inertial,
    num,
    rpy,
    vec,
    z_to,
)
from conebot.export.ros2_control import ros2_control_xml
from conebot.model.arm import Arm
from conebot.model.cell import DEFAULT_LINK_RADIUS_M, Cell

ROOT_LINK = "world"
FLOOR_LINK = "floor"
ARM_LINKS = ("base_link", *LINK_NAMES, "tcp", "cone")
"""The arm's links (with ``world`` and ``floor``, names a box may not take)."""
FLOOR_MARGIN_M = 0.5
"""How far the floor's box extends beyond anything the arm can reach [m]."""
MATERIALS = (
    ("conebot_link", LINK_RGBA),
    ("conebot_cone", CONE_RGBA),
    ("conebot_fixture", FIXTURE_RGBA),
    ("conebot_floor", FLOOR_RGBA),
)
"""The URDF materials: name and colour of the links, the cone, the boxes and the floor."""
_NOT_NAME = re.compile(r"[^A-Za-z0-9_]")


def _origin(T: FloatArray) -> str:
    return f'<origin xyz="{vec(T[:3, 3])}" rpy="{vec(rpy(T[:3, :3]))}"/>'


def _inertial(mass: float, com: FloatArray, inertia: FloatArray) -> list[str]:
    m = inertia
    return [
        "    <inertial>",
        f'      <origin xyz="{vec(com)}" rpy="0 0 0"/>',
        f'      <mass value="{num(mass)}"/>',
        f'      <inertia ixx="{num(m[0, 0])}" ixy="{num(m[0, 1])}" ixz="{num(m[0, 2])}" '
        f'iyy="{num(m[1, 1])}" iyz="{num(m[1, 2])}" izz="{num(m[2, 2])}"/>',
        "    </inertial>",
    ]


def _shapes(pieces: list[tuple[str, str]], material: str) -> list[str]:
    """A ``<visual>`` (with ``material``) and a ``<collision>`` of each (origin, geometry)."""
    out = []
    for origin, geometry in pieces:
        out += [
            "    <visual>",
            f"      {origin}",
            f"      <geometry>{geometry}</geometry>",
            f'      <material name="{material}"/>',
            "    </visual>",
        ]
    for origin, geometry in pieces:
        out += [
            "    <collision>",
            f"      {origin}",
            f"      <geometry>{geometry}</geometry>",
            "    </collision>",
        ]
    return out


def _capsule(a: FloatArray, b: FloatArray, r: float) -> list[tuple[str, str]]:
    """The capsule ab (cylinder + end spheres) in the link frame as (origin, geometry) pieces."""
    if r <= 0:
        return []
    out = []
    L = float(np.linalg.norm(b - a))
    if L > 0:
        T = np.eye(4)
        T[:3, :3] = z_to(b - a)
        T[:3, 3] = (a + b) / 2
        out.append((_origin(T), f'<cylinder radius="{num(r)}" length="{num(L)}"/>'))
    for end in (a, b) if L > 0 else (a,):
        out.append((f'<origin xyz="{vec(end)}" rpy="0 0 0"/>', f'<sphere radius="{num(r)}"/>'))
    return out


def _materials() -> list[str]:
    return [
        f'  <material name="{m}"><color rgba="{vec(rgba)}"/></material>' for m, rgba in MATERIALS
    ]


def _arm(arm: Arm, radii: Sequence[float], cone_radius: float, payload_kg: float) -> list[str]:
    """The arm's links and joints, ``base_link`` to ``cone``."""
    dyn = require_dynamics(arm)
    placements, after = body_frames(arm)
    lim = arm.limits
    out = ['  <link name="base_link"/>']
    for i in range(4):
        com, inertia = link_inertial(dyn.links[i], after[i])
        a, b = capsule_ends(after[i])
        out += [
            f'  <link name="{LINK_NAMES[i]}">',
            *_inertial(dyn.links[i].mass, com, inertia),
            *_shapes(_capsule(a, b, radii[i]), "conebot_link"),
            "  </link>",
        ]
        parent = "base_link" if i == 0 else LINK_NAMES[i - 1]
        v = lim.velocity[i] if math.isfinite(lim.velocity[i]) else MAX_MAGNITUDE
        out += [
            f'  <joint name="{JOINT_NAMES[i]}" type="revolute">',
            f"    {_origin(placements[i])}",
            f'    <parent link="{parent}"/>',
            f'    <child link="{LINK_NAMES[i]}"/>',
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{num(lim.position_min[i])}" upper="{num(lim.position_max[i])}" '
            f'effort="{num(dyn.motors[i].torque_max)}" velocity="{num(v)}"/>',
            f'    <dynamics damping="{num(dyn.motors[i].viscous)}" '
            f'friction="{num(dyn.motors[i].coulomb)}"/>',
            "  </joint>",
        ]
    pl = dyn.payload
    cone = ['  <link name="cone">']
    if payload_kg > 0:
        cone += _inertial(payload_kg, np.zeros(3), np.eye(3) * 0.4 * payload_kg * pl.radius**2)
    if cone_radius > 0:  # conebot's cone sphere is centred at the TCP, −com in this frame
        cone += _shapes(
            [
                (
                    f'<origin xyz="{vec(-np.asarray(pl.com))}" rpy="0 0 0"/>',
                    f'<sphere radius="{num(cone_radius)}"/>',
                )
            ],
            "conebot_cone",
        )
    cone.append("  </link>")
    out += [
        '  <link name="tcp"/>',
        '  <joint name="tcp_joint" type="fixed">',
        f"    {_origin(after[3])}",
        '    <parent link="link4"/>',
        '    <child link="tcp"/>',
        "  </joint>",
        *cone,
        '  <joint name="cone_joint" type="fixed">',
        f'    <origin xyz="{vec(pl.com)}" rpy="0 0 0"/>',
        '    <parent link="tcp"/>',
        '    <child link="cone"/>',
        "  </joint>",
    ]
    return out


def _check(link_radius: Sequence[float], payload_kg: float, cone_radius: float) -> list[float]:
    radii = [float(r) for r in link_radius]
    if len(radii) != 4 or not all(0 <= r <= 1 for r in radii):
        raise InputError.invalid("link_radius", link_radius, "4 radii 0..1 [m]", "argument")
    if not (math.isfinite(payload_kg) and payload_kg >= 0):
        raise InputError.invalid("payload_kg", payload_kg, "finite and ≥ 0 [kg]", "argument")
    if not (math.isfinite(cone_radius) and 0 <= cone_radius <= 1):
        raise InputError.invalid("cone_radius", cone_radius, "0..1 [m]", "argument")
    return radii


def urdf(
    arm: Arm,
    *,
    link_radius: Sequence[float] = (DEFAULT_LINK_RADIUS_M,) * 4,
    payload_kg: float = 0.0,
    cone_radius: float = 0.0,
) -> str:
    """The arm as a URDF document.

    Args:
        arm: An arm with an inertial model (``arm.dynamics``).
        link_radius: Capsule radius of links 1..4 [m] (a cell's ``geometry.link_radius``).
        payload_kg: Mass of the ``cone`` payload body [kg], ≥ 0 (0: no inertial there).
        cone_radius: Radius of the cone's sphere at the TCP [m], 0..1 (0: no cone geometry).

    Returns:
        The URDF text (UTF-8 XML).

    Raises:
        InputError: The arm has no inertial model, or a bad radius or payload.

    Example:
        >>> from conebot.config import load_cell
        >>> urdf(load_cell("compact").arm).startswith("<?xml")
        True
    """
    radii = _check(link_radius, payload_kg, cone_radius)
    out = [
        '<?xml version="1.0" encoding="utf-8"?>',
        f"<robot name={quoteattr(arm.name)}>",
        *_materials(),
        *_arm(arm, radii, cone_radius, payload_kg),
        "</robot>",
        "",
    ]
    return "\n".join(out)


def fixture_links(cell: Cell) -> dict[str, str]:
    """The URDF link of each fixture of the cell: box name (and ``"floor"``) -> link name.

    Raises:
        InputError: Two boxes that would share a link name, or one taking an arm link's name.

    Example:
        >>> from conebot.config import load_cell
        >>> fixture_links(load_cell("compact"))
        {'dispenser': 'dispenser', 'wall': 'wall', 'floor': 'floor'}
    """
    out: dict[str, str] = {}
    taken = {ROOT_LINK, FLOOR_LINK, *ARM_LINKS}
    for b in cell.geometry.boxes:
        link = _NOT_NAME.sub("_", b.name) or "box"
        if link in taken:
            raise InputError.invalid(
                "box",
                b.name,
                "a name whose URDF link (letters, digits and "
                f"_ kept) is not {', '.join(sorted(taken))}",
                f"cell '{cell.name}'",
                why="a clashing name",
            )
        taken.add(link)
        out[b.name] = link
    if cell.geometry.floor is not None:
        out["floor"] = FLOOR_LINK
    return out


def _fixtures(cell: Cell) -> list[str]:
    """The boxes and the floor slab as links fixed to the root."""
    g, links, arm = cell.geometry, fixture_links(cell), cell.arm
    placed = []
    for b in g.boxes:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = b.rotation, b.center
        placed.append((links[b.name], T, 2 * b.half, "conebot_fixture"))
    if g.floor is not None:  # top face on the plane, centred under the base origin
        n = np.asarray(g.floor.normal, dtype=np.float64)
        n = n / np.linalg.norm(n)
        reach = arm.d1 + arm.a2 + arm.a3 + arm.a4 + max(*g.link_radius, g.cone_radius)
        half = reach + abs(g.floor.offset) + FLOOR_MARGIN_M  # every point the arm can reach
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = z_to(n), n * (g.floor.offset - half / 2)
        placed.append((FLOOR_LINK, T, np.array([2 * half, 2 * half, half]), "conebot_floor"))
    out = []
    for link, T, size, material in placed:
        out += [
            f"  <link name={quoteattr(link)}>",
            *_shapes(
                [('<origin xyz="0 0 0" rpy="0 0 0"/>', f'<box size="{vec(size)}"/>')], material
            ),
            "  </link>",
            f'  <joint name={quoteattr(link + "_joint")} type="fixed">',
            f"    {_origin(T)}",
            f'    <parent link="{ROOT_LINK}"/>',
            f"    <child link={quoteattr(link)}/>",
            "  </joint>",
        ]
    return out


def cell_urdf(cell: Cell, *, payload_kg: float | None = None) -> str:
    """The cell's robot description: the arm on ``world``, the fixtures, ``<ros2_control>``.

    Args:
        cell: The cell; its arm needs an inertial model (``[arm.dynamics]``).
        payload_kg: Mass of the ``cone`` body [kg] (default: the empty cone's).

    Returns:
        The URDF text (UTF-8 XML), the robot named as the cell.

    Raises:
        InputError: No inertial model, a negative payload, or a box name that clashes
            (:func:`fixture_links`).

    Example:
        >>> from conebot.config import load_cell
        >>> "<ros2_control" in cell_urdf(load_cell("compact"))
        True
    """
    g = cell.geometry
    mass = require_dynamics(cell.arm).payload.cone_mass if payload_kg is None else payload_kg
    radii = _check(g.link_radius, mass, g.cone_radius)
    out = [
        '<?xml version="1.0" encoding="utf-8"?>',
        f"<robot name={quoteattr(cell.name)}>",
        *_materials(),
        f'  <link name="{ROOT_LINK}"/>',
        '  <joint name="world_joint" type="fixed">',
        '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        f'    <parent link="{ROOT_LINK}"/>',
        '    <child link="base_link"/>',
        "  </joint>",
        *_fixtures(cell),
        *_arm(cell.arm, radii, g.cone_radius, mass),
        *ros2_control_xml(cell),
        "</robot>",
        "",
    ]
    return "\n".join(out)


def write_urdf(path: str | Path, arm: Arm, **kwargs: object) -> None:
    """Write :func:`urdf` of the arm to ``path`` atomically (keyword arguments as there)."""
    text = urdf(arm, **kwargs)  # type: ignore[arg-type]
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_cell_urdf(path: str | Path, cell: Cell, *, payload_kg: float | None = None) -> None:
    """Write :func:`cell_urdf` of the cell to ``path`` atomically."""
    text = cell_urdf(cell, payload_kg=payload_kg)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
