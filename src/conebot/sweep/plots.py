"""Pictures of a sweep, drawn into the caller's axes (or a new pyplot-free figure).

Each ``plot_*`` takes ``ax=None`` and returns the figure; :func:`safety_figures` writes the
standard set with :func:`conebot.viz.render.save_figure` (the layout search's picture is
:func:`plot_convergence`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from conebot.model.cell import Cell
from conebot.sweep.scenario import ScenarioResult
from conebot.viz.render import save_figure
from conebot.viz.scene import new_figure

SIZE = (800, 500)


def _axes(ax: Any) -> tuple[Any, Any]:
    if ax is not None:
        return ax.get_figure(), ax
    return new_figure(SIZE, three_d=False)


def plot_delay_cdf(results: Sequence[ScenarioResult], ax: Any = None) -> Any:
    """Empirical CDF of the SSM delay per cycle [s]."""
    fig, ax = _axes(ax)
    d = np.sort([r.delay_s for r in results])
    ax.step(d, np.arange(1, len(d) + 1) / max(len(d), 1), where="post")
    ax.set(xlabel="delay per cycle [s]", ylabel="fraction of cycles", title="SSM delay (CDF)")
    ax.grid(alpha=0.3)
    return fig


def plot_stops(results: Sequence[ScenarioResult], ax: Any = None) -> Any:
    """Histogram of protective stops per cycle."""
    fig, ax = _axes(ax)
    s = np.array([r.stops for r in results])
    ax.hist(s, bins=np.arange(-0.5, (s.max() if s.size else 0) + 1.5), rwidth=0.8)
    ax.set(xlabel="protective stops per cycle", ylabel="cycles", title="stops per cycle")
    return fig


def plot_margins(results: Sequence[ScenarioResult], ax: Any = None) -> Any:
    """Histogram of each scenario's min(separation − S_p) while moving [m]; 0 marked."""
    fig, ax = _axes(ax)
    m = np.array([r.min_margin_m for r in results])
    m = m[np.isfinite(m)]
    ax.hist(m, bins=40)
    ax.axvline(0.0, color="red", lw=1)
    ax.set(
        xlabel="min(separation − S_p) while moving [m]",
        ylabel="scenarios",
        title="margin to the protective distance",
    )
    return fig


def plot_stop_points(results: Sequence[ScenarioResult], cell: Cell, ax: Any = None) -> Any:
    """Top view (x, y) of where the cone was at each protective stop, with the stations."""
    fig, ax = _axes(ax)
    pts = np.array([p for r in results for p in r.stop_points]).reshape(-1, 3)
    ax.scatter(pts[:, 0], pts[:, 1], s=6, alpha=0.4, label="stops")
    for name in cell.stations:
        x, y, _ = cell.station_tcp(name)
        ax.plot(x, y, "k^")
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.plot(0, 0, "ks", label="base")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="where the arm stops (top view)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(loc="best", fontsize=8)
    return fig


def plot_convergence(history: Sequence[float], shipped_s: float | None, ax: Any = None) -> Any:
    """Worst-order cycle time of each candidate in evaluation order and the best so far [s]."""
    fig, ax = _axes(ax)
    h = np.array(history, dtype=float)
    ok = np.isfinite(h)
    x = np.arange(1, len(h) + 1)
    ax.plot(x[ok], h[ok], ".", alpha=0.5, label="candidate (feasible)")
    best = np.minimum.accumulate(np.where(ok, h, np.inf))
    ax.plot(x[np.isfinite(best)], best[np.isfinite(best)], "-", label="best so far")
    if shipped_s is not None:
        ax.axhline(shipped_s, color="gray", ls="--", label="shipped cell")
    ax.set(xlabel="candidate", ylabel="worst-order cycle time [s]", title="layout search")
    ax.legend(loc="best", fontsize=8)
    return fig


def safety_figures(folder: str | Path, results: Sequence[ScenarioResult], cell: Cell) -> list[Path]:
    """Write delay_cdf.png, stops.png, margins.png and stop_points.png; returns the paths."""
    base = Path(folder)
    out = []
    for name, fig in (
        ("delay_cdf", plot_delay_cdf(results)),
        ("stops", plot_stops(results)),
        ("margins", plot_margins(results)),
        ("stop_points", plot_stop_points(results, cell)),
    ):
        out.append(save_figure(fig, base / f"{name}.png"))
    return out
