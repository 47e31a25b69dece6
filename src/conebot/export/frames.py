"""The body frames every export shares, and the small transforms they are written with.

Each link i is a body whose frame is joint i's frame: it turns about its own z axis, and its
placement in the parent body is ``A_{i−1}·Rz(θ_offset,i)`` where ``A_i = Tz(d_i)·Tx(a_i)·Rx(α_i)``
(A_0 = identity). The DH frame i is then ``body_i · A_i``, so inertial data given in DH frame i
are mapped into the body frame by A_i. The TCP (frame 4) sits at A_4 in link 4.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from conebot._validate import FloatArray
from conebot.model.arm import Arm, dh_chain
from conebot.model.inertia import LinkInertia

LINK_NAMES = ("link1", "link2", "link3", "link4")
JOINT_NAMES = ("joint1", "joint2", "joint3", "joint4")
"""Names of the bodies and joints in every exported file (and the trajectory's joint names)."""
LINK_RGBA = (0.9, 0.5, 0.2, 1.0)
CONE_RGBA = (0.95, 0.85, 0.6, 1.0)
FIXTURE_RGBA = (0.6, 0.6, 0.7, 1.0)
FLOOR_RGBA = (0.8, 0.8, 0.75, 1.0)
"""Colours (red, green, blue, alpha in 0..1) of the links, the cone, the boxes and the floor in
every exported model (MJCF geoms, URDF materials)."""


def dh_after(a: float, alpha: float, d: float) -> FloatArray:
    """``Tz(d)·Tx(a)·Rx(α)`` as a (4, 4) transform."""
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[1.0, 0, 0, a], [0, c, -s, 0], [0, s, c, d], [0, 0, 0, 1.0]])


def rot_z(t: float) -> FloatArray:
    """Rotation about z by t [rad] as a (4, 4) transform."""
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])


def body_frames(arm: Arm) -> tuple[list[FloatArray], list[FloatArray]]:
    """(joint placements in their parents, A_i of each link), each four (4, 4) transforms."""
    rows = dh_chain(arm).rows
    placements, after = [], []
    prev = np.eye(4)
    for r in rows:
        placements.append(prev @ rot_z(r.theta))
        prev = dh_after(r.a, r.alpha, r.d)
        after.append(prev)
    return placements, after


def link_inertial(link: LinkInertia, A: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Centre of mass (3,) and inertia about it (3, 3) of a link in its body frame."""
    R = A[:3, :3]
    com: FloatArray = A[:3, :3] @ np.asarray(link.com) + A[:3, 3]
    inertia: FloatArray = R @ link.matrix @ R.T
    return com, inertia


def rpy(R: FloatArray) -> tuple[float, float, float]:
    """Roll, pitch, yaw with ``R = Rz(yaw)·Ry(pitch)·Rx(roll)`` (URDF's convention)."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-12:  # gimbal lock: put everything into roll
        return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def xyaxes(R: FloatArray) -> str:
    """MJCF's ``xyaxes`` of a rotation: its first two columns (exact, no quaternion round-off)."""
    return vec((*R[:, 0], *R[:, 1]))


def z_to(direction: FloatArray) -> FloatArray:
    """A rotation (3, 3) taking z onto the unit vector ``direction``."""
    zz = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0, 0]) if abs(zz[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, zz)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(zz, x), zz])


def num(x: float) -> str:
    """A float as the shortest text that reads back to the same double."""
    return repr(float(x)) if x != 0 else "0"


def vec(v: FloatArray | tuple[float, ...]) -> str:
    """Numbers separated by spaces (XML attribute)."""
    return " ".join(num(x) for x in v)


def capsule_ends(A: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Link i's capsule axis in its body frame: from the origin (o_{i−1}) to A_i's origin."""
    return np.zeros(3), A[:3, 3].copy()


def xml_comment(text: str) -> str:
    """``<!-- text -->``, any ``--`` in the text (which XML forbids there) split by a space.

    Example:
        >>> xml_comment("a--b")
        '<!-- a- -b -->'
    """
    while "--" in text:
        text = text.replace("--", "- -")
    return f"<!-- {text.rstrip('-')} -->"


def quaternion(R: FloatArray) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of a rotation (3, 3), w ≥ 0 (ROS's order).

    Example:
        >>> [round(v, 6) for v in quaternion(rot_z(math.pi / 2)[:3, :3])]
        [0.0, 0.0, 0.707107, 0.707107]
    """
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(R).as_quat(canonical=True).tolist()
    return x, y, z, w


def joint_chain(arm: Arm) -> tuple[list[tuple[float, ...]], tuple[float, ...]]:
    """Per joint i the constant part of ``link(i−1) → link i`` (translation (3,), rotation
    quaternion (x, y, z, w) of the placement, before the joint's own Rz(q_i)), and the static
    pose of ``link4 → tcp``, as in the URDF (:func:`conebot.export.frames.body_frames`)."""
    placements, after = body_frames(arm)
    chain = [(*T[:3, 3].tolist(), *quaternion(T[:3, :3])) for T in placements]
    A = after[3]
    tcp = (*A[:3, 3].tolist(), *quaternion(A[:3, :3]))
    return chain, tcp


def link_poses(chain: Sequence[tuple[float, ...]], q: Sequence[float]) -> list[tuple[float, ...]]:
    """Each joint's transform ``link(i−1) → link i`` at joint angles q (4,) [rad]: the
    placement's quaternion times Rz(q_i)'s, ``(x, y, z, qx, qy, qz, qw)``."""
    out: list[tuple[float, ...]] = []
    for (x, y, z, ax, ay, az, aw), qi in zip(chain, q, strict=True):
        s, c = math.sin(0.5 * qi), math.cos(0.5 * qi)
        out.append((x, y, z, ax * c + ay * s, ay * c - ax * s, aw * s + az * c, aw * c - az * s))
    return out
