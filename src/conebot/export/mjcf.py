"""The whole cell as MJCF (MuJoCo's format): the arm, its motors, the cone, the fixtures.

Capsule links on hinge joints ``joint1`` … ``joint4`` with the rotors' armature and the joints'
friction, a body ``cone`` carrying the payload, the fixtures' boxes and the floor's plane,
torque-limited motors, TCP and joint sensors, a ``home`` keyframe; 1 ms time step. Bodies
follow :mod:`conebot.export.frames`, so body i's pose times A_i is DH frame i.
:func:`servo_model` compiles it (with MuJoCo, imported only there: the ``sim`` extra) and
makes the motors position servos; ``conebot simulate`` (:mod:`conebot.sim.replay`) and the
MuJoCo driver (:mod:`conebot.robot.mujoco`) both run that one model.

What each element is: ``docs/ros.md``, "The MuJoCo model".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from conebot._files import atomic_path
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
    vec,
    xyaxes,
)
from conebot.model.cell import Cell
from conebot.model.shapes import MovingSphere

TIMESTEP_S = 1e-3
"""The simulation step written into the model [s]."""
LINK_BITS, BASE_BITS, FLOOR_BITS = 3, 1, 2
"""contype/conaffinity: link 1 (1) and the floor (2) share no bit; links 2–4 and the cone (3)
meet both; boxes (3) meet everything."""
KP_NM_RAD = 400.0
KV_NM_S_RAD = 40.0
"""Servo gains of every joint [N·m/rad, N·m·s/rad] (those of the measurements in issue 13)."""
PAYLOAD_MIN_KG = 1e-6
""":func:`servo_model` builds the cone body with at least this mass [kg]: a body built
without mass has no inertial, and a simulation could not give it the dispensed portions
later (``model.body_mass``)."""


def _pose(T: np.ndarray) -> str:
    return f'pos="{vec(T[:3, 3])}" xyaxes="{xyaxes(T[:3, :3])}"'


def _full(inertia: np.ndarray) -> str:
    """MJCF's ``fullinertia``: ixx iyy izz ixy ixz iyz."""
    m = inertia
    return vec((m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]))


def mjcf(
    cell: Cell, *, payload_kg: float | None = None, people: Sequence[MovingSphere] = ()
) -> str:
    """The cell as an MJCF document.

    Args:
        cell: The cell; its arm needs an inertial model (``[arm.dynamics]``).
        payload_kg: Mass of the cone body [kg] (default: the empty cone). A simulation
            changes it as portions are dispensed (``model.body_mass``).
        people: People as spheres: mocap bodies ``person1`` … (a simulation moves them).

    Returns:
        The MJCF text (UTF-8 XML).

    Raises:
        InputError: The arm has no inertial model, or a negative payload.

    Example:
        >>> from conebot.config import load_cell
        >>> "<keyframe>" in mjcf(load_cell("compact"))
        True
    """
    arm = cell.arm
    dyn = require_dynamics(arm)
    pl = dyn.payload
    mass = pl.cone_mass if payload_kg is None else float(payload_kg)
    if not (np.isfinite(mass) and mass >= 0):
        raise InputError.invalid("payload_kg", payload_kg, "finite and ≥ 0 [kg]", "argument")
    placements, after = body_frames(arm)
    lim = arm.limits
    geo = cell.geometry
    out = [
        f"<mujoco model={quoteattr('conebot-' + cell.name)}>",
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        f'  <option timestep="{num(TIMESTEP_S)}" gravity="{vec(dyn.gravity)}" '
        'integrator="implicitfast"/>',
        '  <visual><global offwidth="1280" offheight="720"/></visual>',
        "  <worldbody>",
        '    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true"/>',
    ]
    if geo.floor is not None:
        out.append(
            f'    <geom name="floor" type="plane" pos="0 0 {num(geo.floor.offset)}" '
            f'size="0 0 0.05" contype="{FLOOR_BITS}" conaffinity="{FLOOR_BITS}" '
            f'rgba="{vec(FLOOR_RGBA)}"/>'
        )
    for b in geo.boxes:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = b.rotation, b.center
        out.append(
            f'    <geom name={quoteattr(b.name)} type="box" {_pose(T)} '
            f'size="{vec(b.half)}" contype="{LINK_BITS}" conaffinity="{LINK_BITS}" '
            f'rgba="{vec(FIXTURE_RGBA)}"/>'
        )
    for k, person in enumerate(people):
        out += [
            f'    <body name="person{k + 1}" mocap="true" pos="0 0 -1000">',
            f'      <geom name={quoteattr(person.name)} type="sphere" '
            f'size="{num(max(person.radius, 1e-6))}" contype="{LINK_BITS}" '
            f'conaffinity="{LINK_BITS}" rgba="0.3 0.6 0.9 0.5"/>',
            "    </body>",
        ]
    for i in range(4):
        ind = "    " + "  " * i
        com, inertia = link_inertial(dyn.links[i], after[i])
        a, e = capsule_ends(after[i])
        m = dyn.motors[i]
        bits = BASE_BITS if i == 0 else LINK_BITS
        out += [
            f'{ind}<body name="{LINK_NAMES[i]}" {_pose(placements[i])}>',
            f'{ind}  <joint name="{JOINT_NAMES[i]}" type="hinge" axis="0 0 1" '
            f'range="{num(lim.position_min[i])} {num(lim.position_max[i])}" '
            f'armature="{num(m.armature)}" damping="{num(m.viscous)}" '
            f'frictionloss="{num(m.coulomb)}"/>',
            f'{ind}  <inertial pos="{vec(com)}" mass="{num(dyn.links[i].mass)}" '
            f'fullinertia="{_full(inertia)}"/>',
        ]
        r = geo.link_radius[i]
        if r > 0:
            kind = f'fromto="{vec((*a, *e))}"' if np.linalg.norm(e) > 0 else f'pos="{vec(a)}"'
            shape = "capsule" if np.linalg.norm(e) > 0 else "sphere"
            out.append(
                f'{ind}  <geom name="{LINK_NAMES[i]}" type="{shape}" {kind} '
                f'size="{num(r)}" contype="{bits}" conaffinity="{bits}" '
                f'rgba="{vec(LINK_RGBA)}"/>'
            )
    ind = "    " + "  " * 4
    T4 = after[3]
    com_b = T4[:3, :3] @ np.asarray(pl.com) + T4[:3, 3]
    out += [
        f'{ind[:-2]}<site name="tcp" {_pose(T4)} size="0.01"/>',
        f'{ind[:-2]}<body name="cone" pos="{vec(com_b)}">',
    ]
    if mass > 0:
        j = 0.4 * mass * pl.radius**2
        out.append(
            f'{ind}<inertial pos="0 0 0" mass="{num(mass)}" diaginertia="{vec((j, j, j))}"/>'
        )
    if geo.cone_radius > 0:
        out.append(
            f'{ind}<geom name="cone" type="sphere" pos="{vec(T4[:3, 3] - com_b)}" '
            f'size="{num(geo.cone_radius)}" contype="{LINK_BITS}" '
            f'conaffinity="{LINK_BITS}" rgba="{vec(CONE_RGBA)}"/>'
        )
    out.append(f"{ind[:-2]}</body>")
    out += ["    " + "  " * i + "</body>" for i in range(3, -1, -1)]
    out += ["  </worldbody>", "  <actuator>"]
    for i in range(4):
        t = dyn.motors[i].torque_max
        out.append(
            f'    <motor name="{JOINT_NAMES[i]}" joint="{JOINT_NAMES[i]}" '
            f'ctrlrange="{num(-t)} {num(t)}"/>'
        )
    out += [
        "  </actuator>",
        "  <sensor>",
        '    <framepos name="tcp_pos" objtype="site" objname="tcp"/>',
        '    <framelinacc name="tcp_acc" objtype="site" objname="tcp"/>',
        '    <framexaxis name="tcp_xaxis" objtype="site" objname="tcp"/>',
    ]
    out += [f'    <jointpos name="{j}_pos" joint="{j}"/>' for j in JOINT_NAMES]
    out += [f'    <jointvel name="{j}_vel" joint="{j}"/>' for j in JOINT_NAMES]
    home = cell.station("home").q
    out += [
        "  </sensor>",
        "  <keyframe>",
        f'    <key name="home" qpos="{vec(home)}"/>',
        "  </keyframe>",
        "</mujoco>",
        "",
    ]
    return "\n".join(out)


def write_mjcf(path: str | Path, cell: Cell, *, payload_kg: float | None = None) -> None:
    """Write :func:`mjcf` of the cell to ``path`` atomically."""
    text = mjcf(cell, payload_kg=payload_kg)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def mujoco_module() -> Any:
    """mujoco, or an InputError saying how to install it."""
    try:
        import mujoco
    except ImportError:
        raise InputError("simulation needs MuJoCo: pip install 'conebot[sim]'") from None
    return mujoco


def servo_model(
    cell: Cell,
    payload_kg: float | None = None,
    kp: float = KP_NM_RAD,
    kv: float = KV_NM_S_RAD,
    people: Sequence[MovingSphere] = (),
) -> Any:
    """The cell's :func:`mjcf` compiled, its motors made torque-limited position servos.

    Each motor's force is ``clip(u − kp·q − kv·q̇, ±τ_max)`` (MuJoCo's affine bias with the
    control unlimited and the force limited to the cell's motor torques), so a control
    ``u = τ_ff + kp·q_ref + kv·q̇_ref`` is a position servo with a velocity servo on q̇_ref
    and a torque feed-forward τ_ff, the sum clipped at the motor's limit. The integrator is
    explicit Euler: the servo acts on the state at the step's start, as a digital servo
    does, and the acceleration sensor reads the acceleration the step integrates (the
    implicit integrators would fold kv into the step and the sensor would not).

    Args:
        cell: The cell; its arm needs an inertial model.
        payload_kg: Mass the cone body is built with [kg] (default: the empty cone), at least
            :data:`PAYLOAD_MIN_KG`; change it later with ``model.body_mass``.
        kp: Position gain of every joint [N·m/rad], ≥ 0.
        kv: Velocity gain of every joint [N·m·s/rad], ≥ 0.
        people: People as mocap spheres (see :func:`mjcf`).

    Returns:
        A ``mujoco.MjModel``.

    Raises:
        InputError: No MuJoCo, no inertial model, a negative payload or a bad gain.

    Example:
        >>> from conebot.config import load_cell
        >>> float(servo_model(load_cell("compact")).actuator_forcerange[0, 1])
        12.0
    """
    mujoco = mujoco_module()
    dyn = require_dynamics(cell.arm)
    for name, g in (("kp", kp), ("kv", kv)):
        if not (math.isfinite(g) and g >= 0):
            raise InputError.invalid(name, g, "finite and ≥ 0", "argument")
    mass = dyn.payload.cone_mass if payload_kg is None else float(payload_kg)
    if not (math.isfinite(mass) and mass >= 0):
        raise InputError.invalid("payload_kg", payload_kg, "finite and ≥ 0 [kg]", "argument")
    model = mujoco.MjModel.from_xml_string(
        mjcf(cell, payload_kg=max(mass, PAYLOAD_MIN_KG), people=people)
    )
    model.actuator_biastype[:] = mujoco.mjtBias.mjBIAS_AFFINE
    model.actuator_biasprm[:, :3] = [0.0, -kp, -kv]
    model.actuator_ctrllimited[:] = 0
    model.actuator_forcelimited[:] = 1
    model.actuator_forcerange[:] = np.column_stack([-dyn.torque_max, dyn.torque_max])
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    return model
