"""``visualization_msgs/MarkerArray`` of the cell for the flight recorder: fixtures, people,
their protective separation distance.

Every marker is in ``base_link`` (the cell's base frame). Namespaces: ``fixtures`` (a cube per
box, a thin square for the floor; forever), ``people`` (a sphere of the person's radius) and
``protective`` (a sphere of radius r + S_p about the person the monitor slows down for: the
arm's links are to stay outside it), each living a short ``lifetime``, the person's name in
its ``text``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.export.frames import quaternion, z_to
from conebot.model.cell import Cell

FRAME = "base_link"
FIXTURE_RGBA = (0.55, 0.55, 0.6, 0.6)
FLOOR_RGBA = (0.85, 0.83, 0.78, 0.4)
PERSON_RGBA = (0.89, 0.47, 0.76, 0.7)
PROTECTIVE_RGBA = (0.9, 0.1, 0.1, 0.15)
FLOOR_SIDE_M = 3.0
FLOOR_THICKNESS_M = 0.002
NS = 1_000_000_000


Vec = Sequence[float] | FloatArray


def _marker(
    store: Any,
    ns: int,
    space: str,
    k: int,
    kind: int,
    center: Vec,
    quat: Vec,
    scale: Vec,
    rgba: Vec,
    lifetime_s: float,
    text: str = "",
) -> Any:
    T = store.types
    M = T["visualization_msgs/msg/Marker"]
    Time, Duration = T["builtin_interfaces/msg/Time"], T["builtin_interfaces/msg/Duration"]
    g = "geometry_msgs/msg/"
    life = round(lifetime_s * 1e9)
    return M(
        header=T["std_msgs/msg/Header"](stamp=Time(sec=ns // NS, nanosec=ns % NS), frame_id=FRAME),
        ns=space,
        id=k,
        type=kind,
        action=M.ADD,
        pose=T[g + "Pose"](
            position=T[g + "Point"](x=float(center[0]), y=float(center[1]), z=float(center[2])),
            orientation=T[g + "Quaternion"](*(float(v) for v in quat)),
        ),
        scale=T[g + "Vector3"](*(float(v) for v in scale)),
        color=T["std_msgs/msg/ColorRGBA"](*(float(v) for v in rgba)),
        lifetime=Duration(sec=life // NS, nanosec=life % NS),
        frame_locked=False,
        points=[],
        colors=[],
        texture_resource="",
        texture=T["sensor_msgs/msg/CompressedImage"](
            header=T["std_msgs/msg/Header"](stamp=Time(sec=0, nanosec=0), frame_id=""),
            format="",
            data=np.zeros(0, dtype=np.uint8),
        ),
        uv_coordinates=[],
        text=text,
        mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"](
            filename="", data=np.zeros(0, dtype=np.uint8)
        ),
        mesh_use_embedded_materials=False,
    )


def fixture_markers(store: Any, cell: Cell, ns: int) -> Any:
    """The cell's boxes (cubes) and floor (a thin square about the base) stamped ``ns``;
    ``store`` is a rosbags type store (ROS 2)."""
    M = store.types["visualization_msgs/msg/Marker"]
    out = []
    g = cell.geometry
    for k, box in enumerate(g.boxes):
        quat = quaternion(box.rotation)
        out.append(
            _marker(
                store, ns, "fixtures", k, M.CUBE, box.center, quat, 2 * box.half, FIXTURE_RGBA, 0.0
            )
        )
    if g.floor is not None:
        n = np.asarray(g.floor.normal, dtype=np.float64)
        n = n / np.linalg.norm(n)
        quat = quaternion(z_to(n))
        out.append(
            _marker(
                store,
                ns,
                "fixtures",
                len(g.boxes),
                M.CUBE,
                n * g.floor.offset,
                quat,
                (FLOOR_SIDE_M, FLOOR_SIDE_M, FLOOR_THICKNESS_M),
                FLOOR_RGBA,
                0.0,
            )
        )
    return store.types["visualization_msgs/msg/MarkerArray"](markers=out)


def people_markers(
    store: Any,
    ns: int,
    centers: FloatArray,
    radii: FloatArray,
    names: Sequence[str],
    binding: str,
    protective_m: float,
    lifetime_s: float,
) -> Any:
    """A sphere per person, and the binding person's S_p sphere (if ``protective_m`` is
    finite), each living ``lifetime_s`` [s]."""
    M = store.types["visualization_msgs/msg/Marker"]
    out = []
    one = (0.0, 0.0, 0.0, 1.0)
    for k, (c, r, name) in enumerate(zip(centers.reshape(-1, 3), radii, names, strict=True)):
        d = 2 * float(r)
        out.append(
            _marker(
                store, ns, "people", k, M.SPHERE, c, one, (d, d, d), PERSON_RGBA, lifetime_s, name
            )
        )
        if name == binding and math.isfinite(protective_m):
            d = 2 * (float(r) + protective_m)
            out.append(
                _marker(
                    store,
                    ns,
                    "protective",
                    k,
                    M.SPHERE,
                    c,
                    one,
                    (d, d, d),
                    PROTECTIVE_RGBA,
                    lifetime_s,
                    name,
                )
            )
    return store.types["visualization_msgs/msg/MarkerArray"](markers=out)
