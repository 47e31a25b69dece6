"""Still pictures: the arm in the cell, joint profiles, the TCP path, the workspace map.

Each ``plot_*`` function draws into the axes it is given (or a new, pyplot-free figure) and
returns the figure; :func:`save_figure` writes it (atomically). Only the command line picks
file names and sizes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from conebot._files import atomic_path
from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.ik.closed_form_batch import ik_batch
from conebot.model.cell import Cell
from conebot.model.kinematics import tcp_position, tcp_velocity_acceleration
from conebot.model.singularity import singularity_margin
from conebot.trajectory.plan import Plan
from conebot.viz.scene import (
    LINK_COLORS,
    SUPPORTED,
    cell_bounds,
    draw_arm,
    draw_cell,
    draw_path,
    new_figure,
    set_equal,
    sphere_mesh,
)


def check_output(path: str | Path, allowed: Sequence[str] = SUPPORTED) -> Path:
    """Validate an output path: known suffix, existing folder, not a directory.

    Raises:
        InputError: Naming the path and what is allowed.
    """
    p = Path(path)
    if p.suffix.lower() not in allowed:
        raise InputError(
            f"{p}: unsupported format {p.suffix or '(none)'}; allowed: {', '.join(allowed)}"
        )
    try:
        if str(p.parent) and not p.parent.is_dir():
            raise InputError(f"{p}: folder {p.parent} does not exist")
        if p.is_dir():
            raise InputError(f"{p} is a directory")
    except OSError as exc:  # ENAMETOOLONG and friends
        raise InputError(f"{p}: cannot write ({exc.strerror or exc})") from None
    return p


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write a figure to ``path`` (format from the suffix), atomically; returns the path.

    Raises:
        InputError: For an unsupported suffix or an unwritable place.
    """
    out = check_output(path)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=out.suffix.lower().lstrip(".").replace("jpg", "jpeg"))
    return out


def _figure_of(ax: Any, size: tuple[int, int], three_d: bool = True) -> tuple[Any, Any]:
    if ax is not None:
        return ax.get_figure(), ax
    return new_figure(size, three_d=three_d)


def plot_arm(
    cell: Cell,
    q: FloatArray,
    *,
    ax: Any = None,
    size: tuple[int, int] = (800, 700),
    frames: bool = False,
    spheres: Sequence[tuple[FloatArray, float]] = (),
    contact: Sequence[bool] | None = None,
    title: str | None = None,
) -> Any:
    """Draw the arm at q in its cell (stations, boxes, floor) with optional DH triads and
    spheres; links in ``contact`` are red. Returns the figure.

    Args:
        cell: The cell.
        q: Configuration (4,) [rad].
        ax: A matplotlib 3-D axes to draw into (default: a new figure of ``size`` pixels).
        size: Figure size in pixels when ``ax`` is None.
        frames: Draw the DH frame triads.
        spheres: (centre (3,), radius) of spheres to draw [m].
        contact: Five flags (links 1..4, cone) drawn red when set.
        title: Axes title (default: the arm and q in degrees).
    """
    fig, ax = _figure_of(ax, size)
    qa = np.asarray(q, dtype=float)
    draw_cell(ax, cell)
    draw_arm(ax, cell, qa, frames=frames, contact=contact)
    for c, r in spheres:
        ax.plot_surface(*sphere_mesh(np.asarray(c), r), color="#e377c2", alpha=0.45, linewidth=0)
    lo, hi = cell_bounds(cell, [np.asarray(c) for c, _ in spheres])
    set_equal(ax, lo, hi)
    deg = np.degrees(qa)
    ax.set_title(
        title or f"{cell.arm.name} arm, q = ({', '.join(f'{v:.1f}' for v in deg)})°", fontsize=10
    )
    fig.tight_layout()
    return fig


def plot_profiles(
    plan: Plan,
    cell: Cell,
    *,
    axes: Sequence[Any] | None = None,
    size: tuple[int, int] = (1100, 900),
) -> Any:
    """Joint position, velocity and acceleration against time, limits dashed, dwells shaded.

    Args:
        plan: The plan.
        cell: Its cell (for the limits).
        axes: Three 2-D axes (position, velocity, acceleration); default: a new figure.
        size: Figure size in pixels when ``axes`` is None.

    Returns:
        The figure.
    """
    if axes is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(size[0] / 100, size[1] / 100), dpi=100)
        axes = fig.subplots(3, 1, sharex=True)
    else:
        fig = axes[0].get_figure()
    t = np.union1d(np.linspace(0, plan.cycle_time_s, 3000), plan.breakpoints)
    q, qd, qdd, _ = plan.evaluate(t)
    lim = cell.arm.limits
    for ax, data, name, unit, bounds in (
        (axes[0], q, "position", "deg", None),
        (axes[1], qd, "velocity", "deg/s", lim.velocity),
        (axes[2], qdd, "acceleration", "deg/s²", lim.acceleration),
    ):
        for j in range(4):
            ax.plot(t, np.degrees(data[:, j]), color=LINK_COLORS[j], label=f"q{j + 1}", lw=1.4)
            if bounds is not None and math.isfinite(bounds[j]):
                for sgn in (1, -1):
                    ax.axhline(
                        sgn * math.degrees(bounds[j]),
                        color=LINK_COLORS[j],
                        ls="--",
                        lw=0.8,
                        alpha=0.7,
                    )
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(alpha=0.3)
    for seg in plan.segments:
        for ax in axes:
            ax.axvline(seg.start_s, color="#999999", lw=0.5, alpha=0.6)
            if seg.kind == "dwell":
                ax.axvspan(seg.start_s, seg.start_s + seg.duration_s, color="#f2e6c9", alpha=0.6)
        if seg.kind == "dwell":
            axes[0].text(
                seg.start_s + seg.duration_s / 2,
                axes[0].get_ylim()[1],
                seg.label,
                rotation=90,
                va="top",
                ha="center",
                fontsize=7,
            )
    axes[0].legend(loc="lower left", ncol=4, fontsize=8)
    axes[2].set_xlabel("time [s]")
    fig.suptitle(
        f"order {' → '.join(plan.order)} on cell {cell.name}: joint profiles "
        f"({plan.law}; limits dashed; dwells shaded)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def plot_tcp(
    plan: Plan, cell: Cell, *, fig: Any = None, size: tuple[int, int] = (1100, 500)
) -> Any:
    """The TCP path in 3-D and the cone's acceleration against time, the bound dashed.

    Args:
        plan: The plan.
        cell: Its cell.
        fig: A figure to draw into (two axes are added); default: a new one of ``size`` px.
        size: Figure size in pixels when ``fig`` is None.

    Returns:
        The figure.
    """
    if fig is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(size[0] / 100, size[1] / 100), dpi=100)
    t = np.union1d(np.linspace(0, plan.cycle_time_s, 3000), plan.breakpoints)
    q, qd, qdd, _ = plan.evaluate(t)
    p = tcp_position(cell.arm, q)
    _, acc = tcp_velocity_acceleration(cell.arm, q, qd, qdd)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    draw_cell(ax, cell)
    draw_path(ax, plan, cell)
    lo, hi = cell_bounds(cell, list(p))
    set_equal(ax, lo, hi)
    ax.set_title("TCP path", fontsize=10)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(t, np.linalg.norm(acc, axis=1), color="#8c564b", lw=1.2, label="|p̈| cone")
    if cell.cone_accel_max_mps2 is not None:
        ax2.axhline(cell.cone_accel_max_mps2, color="#d62728", ls="--", label="cone limit")
    for seg in plan.segments:
        if seg.kind == "dwell":
            ax2.axvspan(seg.start_s, seg.start_s + seg.duration_s, color="#f2e6c9", alpha=0.6)
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("cone acceleration [m/s²]")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_workspace(
    cell: Cell, *, ax: Any = None, size: tuple[int, int] = (900, 750), resolution: int = 300
) -> Any:
    """The level-cone workspace in the arm's vertical plane, coloured by singularity margin.

    Signed radius on the horizontal axis (negative: reaching back over the base), height on
    the vertical; each point's colour is the best margin over its IK branches; the singular
    sets (base axis, stretched and folded elbow) are drawn; stations are projected.

    Args:
        cell: The cell (its arm and stations).
        ax: A 2-D axes to draw into; default: a new figure of ``size`` pixels.
        size: Figure size in pixels when ``ax`` is None.
        resolution: Grid points per axis.

    Returns:
        The figure.
    """
    fig, ax = _figure_of(ax, size, three_d=False)
    arm = cell.arm
    R = arm.a2 + arm.a3 + arm.a4
    rr = np.linspace(-R * 1.05, R * 1.05, resolution)
    zz = np.linspace(
        arm.d1 - (arm.a2 + arm.a3) * 1.05, arm.d1 + (arm.a2 + arm.a3) * 1.05, resolution
    )
    RR, ZZ = np.meshgrid(rr, zz)
    P = np.stack([RR.ravel(), np.zeros(RR.size), ZZ.ravel()], axis=1)
    sol = ik_batch(arm, P, verify=False)
    marg = np.full((P.shape[0], 4), np.nan)
    for k in range(4):
        ok = sol.valid[:, k]
        marg[ok, k] = singularity_margin(arm, sol.q[ok, k, :3])
    with np.errstate(all="ignore"):
        best = np.nanmax(np.where(sol.valid, marg, -np.inf), axis=1)
    best[~np.isfinite(best)] = np.nan  # unreachable: left blank
    M = best.reshape(RR.shape)
    im = ax.pcolormesh(RR, ZZ, M, shading="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label="singularity margin [m] (best IK branch)")
    th = np.linspace(0, 2 * math.pi, 400)
    for sgn in (1, -1):
        cx = sgn * arm.a4
        ax.plot(
            cx + (arm.a2 + arm.a3) * np.cos(th),
            arm.d1 + (arm.a2 + arm.a3) * np.sin(th),
            color="#d62728",
            lw=1.2,
            label="elbow stretched" if sgn == 1 else None,
        )
        if abs(arm.a2 - arm.a3) > 1e-9:
            ax.plot(
                cx + abs(arm.a2 - arm.a3) * np.cos(th),
                arm.d1 + abs(arm.a2 - arm.a3) * np.sin(th),
                color="#ff7f0e",
                lw=1.2,
                label="elbow folded" if sgn == 1 else None,
            )
        else:
            ax.plot(
                [cx], [arm.d1], "o", color="#ff7f0e", label="elbow folded" if sgn == 1 else None
            )
    ax.axvline(0, color="#bbbbbb", lw=1.5, ls="--", label="base axis")
    for name, st in cell.stations.items():
        p = cell.station_tcp(name)
        # project into the plane of the station's own q1: signed radius along (cos q1, sin q1)
        r = p[0] * math.cos(st.q[0]) + p[1] * math.sin(st.q[0])
        ax.plot(r, p[2], "w^", markeredgecolor="k")
        ax.annotate(
            name, (r, p[2]), textcoords="offset points", xytext=(4, 4), color="white", fontsize=8
        )
    ax.set_aspect("equal")
    ax.set_xlabel("signed radius r [m] (negative: reaching back over the base)")
    ax.set_ylabel("height z [m]")
    ax.set_title(
        f"Level-cone workspace of arm '{arm.name}': singular only on the red/orange "
        "sets and the base axis\n(the paper's 'always singular' came from a different, "
        "planar table)",
        fontsize=9,
    )
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig
