"""Drawing the arm and the cell into a matplotlib 3-D axes (artists kept for animation).

Everything here draws into an axes the caller gives, or a new :class:`matplotlib.figure.Figure`
that belongs to no pyplot state: the library never picks a backend (Jupyter keeps its own).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.model.cell import Cell
from conebot.model.kinematics import frames as all_frames
from conebot.model.shapes import BOX_FACES, Box, link_capsules
from conebot.trajectory.plan import Plan

LINK_COLORS = ("#4c72b0", "#55a868", "#dd8452", "#8172b2")
PATH_COLOR = "#1f77b4"
DETOUR_COLOR = "#ff7f0e"
CONTACT_COLOR = "#d62728"
CONE_COLOR = "#c8a165"
SUPPORTED = (".png", ".svg", ".pdf", ".jpg", ".jpeg")


SIZE_RANGE_PX = (64, 8000)


def parse_size(text: str) -> tuple[int, int]:
    """``'800x600'`` → (800, 600) pixels.

    Raises:
        InputError: Naming the text and the allowed form and range.

    Example:
        >>> parse_size("800x600")
        (800, 600)
    """
    lo, hi = SIZE_RANGE_PX
    allowed = f"WIDTHxHEIGHT in pixels, each {lo}..{hi}, e.g. 800x600"
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputError.invalid("size", text, allowed) from None
    if not (lo <= w <= hi and lo <= h <= hi):
        raise InputError.invalid("size", text, allowed)
    return w, h


def new_figure(size: tuple[int, int], dpi: int = 100, *, three_d: bool = True) -> tuple[Any, Any]:
    """A figure of exactly ``size`` pixels (no pyplot, no backend switch) and one axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    if not three_d:
        return fig, fig.add_subplot()
    # draw in a fixed order (floor, boxes, stations, arm) rather than mplot3d's depth sort,
    # which puts the translucent floor over the links from some views
    ax = fig.add_subplot(projection="3d", computed_zorder=False)
    return fig, ax


def cell_bounds(cell: Cell, extra: Sequence[FloatArray] = ()) -> tuple[FloatArray, FloatArray]:
    """Axis-aligned bounds of the arm's reach, the stations and the boxes [m]."""
    arm = cell.arm
    reach = arm.a2 + arm.a3 + arm.a4
    lo = np.array([-reach, -reach, 0.0])
    hi = np.array([reach, reach, arm.d1 + arm.a2 + arm.a3])
    pts = [lo, hi, *extra]
    for b in cell.geometry.boxes:
        pts += [b.center - b.half, b.center + b.half]
    P = np.array(pts)
    return P.min(axis=0), P.max(axis=0)


def set_equal(ax: Any, lo: FloatArray, hi: FloatArray) -> None:
    """Equal scaling on all three axes, metres."""
    pad = 0.05 * float(np.max(hi - lo))
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))  # equal scaling: box sides proportional to the ranges
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")


def _box_faces(box: Box) -> list[FloatArray]:
    v = box.vertices()
    return [v[list(f)] for f in BOX_FACES]


def draw_cell(ax: Any, cell: Cell, *, labels: bool = True) -> None:
    """Stations as labelled markers, static boxes, the floor."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    for name in cell.stations:
        p = cell.station_tcp(name)
        ax.scatter(*p, marker="^", s=40, color="#333333", depthshade=False)
        if labels:
            ax.text(p[0], p[1], p[2] + 0.04 * cell.arm.a2 * 2, name, fontsize=8, color="#333333")
    for b in cell.geometry.boxes:
        ax.add_collection3d(
            Poly3DCollection(
                _box_faces(b),
                facecolor="#bbbbbb",
                alpha=0.35,
                edgecolor="#777777",
                linewidth=0.5,
                zorder=1,
            )
        )
    if cell.geometry.floor is not None:
        lo, hi = cell_bounds(cell)
        z = cell.geometry.floor.offset
        xx, yy = np.meshgrid([lo[0], hi[0]], [lo[1], hi[1]])
        ax.plot_surface(xx, yy, np.full_like(xx, z), color="#e8e4da", alpha=0.5, zorder=0)


def draw_path(ax: Any, plan: Plan, cell: Cell, *, samples: int = 60) -> None:
    """The TCP path of every move: straight legs in blue, detours (the moves into and out of
    a via configuration) in orange, each via marked with a diamond and labelled."""
    from conebot.model.kinematics import tcp_position

    shown: set[str] = set()
    for seg in plan.moves:
        if seg.move is None:
            continue
        q = seg.move.evaluate(np.linspace(0.0, seg.duration_s, samples))[0]
        p = tcp_position(cell.arm, q)
        detour = "via" in (seg.origin, seg.target)
        label = "detour" if detour else "straight"
        ax.plot(
            *p.T,
            color=DETOUR_COLOR if detour else PATH_COLOR,
            lw=2.0 if detour else 1.5,
            label=None if label in shown else label,
        )
        shown.add(label)
        if seg.target == "via":
            ax.scatter(*p[-1], marker="D", s=30, color=DETOUR_COLOR, depthshade=False)
            ax.text(*p[-1], " via", fontsize=7, color=DETOUR_COLOR)
    if shown:
        ax.legend(fontsize=7, loc="upper left")


@dataclass
class ArmArtists:
    """The artists of one drawn arm, updated in place by :func:`update_arm`."""

    links: list[Any]
    joints: Any
    cone: Any
    triads: list[Any]


def draw_arm(
    ax: Any,
    cell: Cell,
    q: FloatArray,
    *,
    frames: bool = False,
    contact: Sequence[bool] | None = None,
) -> ArmArtists:
    """The arm at q: links in their own colours (red where ``contact``), joints, the cone."""
    g = cell.geometry
    seg, cone = link_capsules(cell.arm, q)
    scale = 2.2 * 72 / 0.05  # points per metre of link radius, roughly
    links = []
    for i in range(4):
        color = CONTACT_COLOR if contact is not None and contact[i] else LINK_COLORS[i]
        (ln,) = ax.plot(
            *seg[i].T,
            color=color,
            linewidth=max(2.0, g.link_radius[i] * scale / 20),
            solid_capstyle="round",
            zorder=5,
        )
        links.append(ln)
    o = np.vstack([seg[:, 0], seg[-1:, 1]])
    joints = ax.plot(*o.T, "o", color="#222222", markersize=5, zorder=6)[0]
    cone_color = CONTACT_COLOR if contact is not None and contact[4] else CONE_COLOR
    cone_art = ax.plot(
        *cone, "o", color=cone_color, markersize=10, markeredgecolor="#7a5b2e", zorder=6
    )[0]
    triads = []
    if frames:
        F = all_frames(cell.arm, q)
        L = 0.15 * (cell.arm.a2 + cell.arm.a3) / 2
        for Fi in F:
            for k, col in enumerate(("#e41a1c", "#4daf4a", "#377eb8")):
                a = Fi[:3, 3]
                b = a + L * Fi[:3, k]
                triads.append(ax.plot(*np.array([a, b]).T, color=col, linewidth=1.2)[0])
    return ArmArtists(links, joints, cone_art, triads)


def update_arm(
    art: ArmArtists, cell: Cell, q: FloatArray, contact: Sequence[bool] | None = None
) -> None:
    """Move an arm drawn by :func:`draw_arm` to q (no redraw of the figure)."""
    seg, cone = link_capsules(cell.arm, q)
    for i, ln in enumerate(art.links):
        ln.set_data_3d(*seg[i].T)
        ln.set_color(CONTACT_COLOR if contact is not None and contact[i] else LINK_COLORS[i])
    o = np.vstack([seg[:, 0], seg[-1:, 1]])
    art.joints.set_data_3d(*o.T)
    art.cone.set_data_3d([cone[0]], [cone[1]], [cone[2]])
    art.cone.set_color(CONTACT_COLOR if contact is not None and contact[4] else CONE_COLOR)


def sphere_mesh(center: FloatArray, r: float, n: int = 12) -> tuple[FloatArray, ...]:
    """Surface mesh of a sphere for plot_surface."""
    u = np.linspace(0, 2 * math.pi, n)
    v = np.linspace(0, math.pi, n // 2 + 1)
    x = center[0] + r * np.outer(np.cos(u), np.sin(v))
    y = center[1] + r * np.outer(np.sin(u), np.sin(v))
    z = center[2] + r * np.outer(np.ones_like(u), np.cos(v))
    return x, y, z
