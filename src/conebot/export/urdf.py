"""The arm as URDF: links with inertials and capsule collision geometry, limited joints.

URDF has no capsule, so each link's capsule is written as a cylinder and two spheres (the
usual equivalent). Bodies follow :mod:`conebot.export.frames`; joint names are ``joint1`` …
``joint4``, links ``base_link``, ``link1`` … ``link4``, ``tcp`` (frame 4) and ``cone`` (the
payload, a solid sphere, when its mass is > 0). Velocity limits that are unbounded in conebot
are written as 10⁶ rad/s (URDF has no "unbounded"; conebot refuses faster inputs).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from conebot._files import atomic_path
from conebot._validate import MAX_MAGNITUDE, FloatArray
from conebot.dynamics.rnea import require_dynamics
from conebot.errors import InputError
from conebot.export.frames import (
    JOINT_NAMES,
    LINK_NAMES,
    body_frames,
    capsule_ends,
    link_inertial,
    num,
    rpy,
    vec,
    z_to,
)
from conebot.model.arm import Arm
from conebot.planning.cell import DEFAULT_LINK_RADIUS_M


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


def _capsule(a: FloatArray, b: FloatArray, r: float) -> list[str]:
    """Collision elements of the capsule ab (cylinder + end spheres) in the link frame."""
    if r <= 0:
        return []
    out = []
    L = float(np.linalg.norm(b - a))
    if L > 0:
        T = np.eye(4)
        T[:3, :3] = z_to(b - a)
        T[:3, 3] = (a + b) / 2
        out += ["    <collision>", f"      {_origin(T)}",
                f'      <geometry><cylinder radius="{num(r)}" length="{num(L)}"/></geometry>',
                "    </collision>"]  # fmt: skip
    for end in (a, b) if L > 0 else (a,):
        out += ["    <collision>", f'      <origin xyz="{vec(end)}" rpy="0 0 0"/>',
                f'      <geometry><sphere radius="{num(r)}"/></geometry>',
                "    </collision>"]  # fmt: skip
    return out


def urdf(arm: Arm, *, link_radius: Sequence[float] = (DEFAULT_LINK_RADIUS_M,) * 4,
         payload_kg: float = 0.0) -> str:  # fmt: skip
    """The arm as a URDF document.

    Args:
        arm: An arm with an inertial model (``arm.dynamics``).
        link_radius: Capsule radius of links 1..4 [m] (a cell's ``geometry.link_radius``).
        payload_kg: Mass of the ``cone`` payload body [kg], ≥ 0 (0: no inertial there).

    Returns:
        The URDF text (UTF-8 XML).

    Raises:
        InputError: The arm has no inertial model, or a bad radius or payload.

    Example:
        >>> from conebot.config import load_cell
        >>> urdf(load_cell("compact").arm).startswith("<?xml")
        True
    """
    dyn = require_dynamics(arm)
    radii = [float(r) for r in link_radius]
    if len(radii) != 4 or not all(0 <= r <= 1 for r in radii):
        raise InputError.invalid("link_radius", link_radius, "4 radii 0..1 [m]", "argument")
    if not (math.isfinite(payload_kg) and payload_kg >= 0):
        raise InputError.invalid("payload_kg", payload_kg, "finite and ≥ 0 [kg]", "argument")
    placements, after = body_frames(arm)
    lim = arm.limits
    out = ['<?xml version="1.0" encoding="utf-8"?>', f"<robot name={quoteattr(arm.name)}>",
           '  <link name="base_link"/>']  # fmt: skip
    for i in range(4):
        com, inertia = link_inertial(dyn.links[i], after[i])
        a, b = capsule_ends(after[i])
        out += [f'  <link name="{LINK_NAMES[i]}">',
                *_inertial(dyn.links[i].mass, com, inertia), *_capsule(a, b, radii[i]),
                "  </link>"]  # fmt: skip
        parent = "base_link" if i == 0 else LINK_NAMES[i - 1]
        v = lim.velocity[i] if math.isfinite(lim.velocity[i]) else MAX_MAGNITUDE
        out += [f'  <joint name="{JOINT_NAMES[i]}" type="revolute">',
                f"    {_origin(placements[i])}", f'    <parent link="{parent}"/>',
                f'    <child link="{LINK_NAMES[i]}"/>', '    <axis xyz="0 0 1"/>',
                f'    <limit lower="{num(lim.position_min[i])}" upper="{num(lim.position_max[i])}" '
                f'effort="{num(dyn.motors[i].torque_max)}" velocity="{num(v)}"/>',
                f'    <dynamics damping="{num(dyn.motors[i].viscous)}" '
                f'friction="{num(dyn.motors[i].coulomb)}"/>', "  </joint>"]  # fmt: skip
    pl = dyn.payload
    cone = ['  <link name="cone">']
    if payload_kg > 0:
        cone += _inertial(payload_kg, np.zeros(3), np.eye(3) * 0.4 * payload_kg * pl.radius**2)
    cone.append("  </link>")
    out += ['  <link name="tcp"/>', '  <joint name="tcp_joint" type="fixed">',
            f"    {_origin(after[3])}", '    <parent link="link4"/>', '    <child link="tcp"/>',
            "  </joint>", *cone, '  <joint name="cone_joint" type="fixed">',
            f'    <origin xyz="{vec(pl.com)}" rpy="0 0 0"/>', '    <parent link="tcp"/>',
            '    <child link="cone"/>', "  </joint>", "</robot>", ""]  # fmt: skip
    return "\n".join(out)


def write_urdf(path: str | Path, arm: Arm, **kwargs: object) -> None:
    """Write :func:`urdf` of the arm to ``path`` atomically (keyword arguments as there)."""
    text = urdf(arm, **kwargs)  # type: ignore[arg-type]
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
