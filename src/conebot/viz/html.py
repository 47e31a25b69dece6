"""A self-contained interactive viewer (plotly, its JavaScript embedded): works offline."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from conebot._files import atomic_path
from conebot.errors import InputError
from conebot.model.cell import Cell
from conebot.model.kinematics import tcp_position
from conebot.model.shapes import MovingSphere, link_capsules
from conebot.safety.safe_plan import SafePlan
from conebot.trajectory.plan import Plan
from conebot.viz.render import check_output
from conebot.viz.scene import CONE_COLOR, LINK_COLORS

HTML_FPS = 10.0


def write_html(
    plan: Plan,
    cell: Cell,
    path: str | Path,
    *,
    fps: float = HTML_FPS,
    obstacles: Sequence[MovingSphere] = (),
    safe: SafePlan | None = None,
) -> tuple[Path, int]:
    """Write the cycle as one HTML file: a 3-D arm with play, pause and a time slider, the
    stations and the obstacles; with ``safe`` (speed-and-separation monitoring) it plays the
    monitored timeline. Returns the path and the number of animation frames."""
    import plotly.graph_objects as go

    out = check_output(path, (".html",))
    if not (math.isfinite(fps) and 1 <= fps <= 60):
        raise InputError.invalid("fps", fps, "1..60 frames per second")
    duration = safe.cycle_time_s if safe is not None else plan.cycle_time_s
    n = max(int(duration * fps) + 1, 2)
    t = np.linspace(0.0, duration, n)
    if safe is not None:
        q, sigma = safe.configuration_at(t)
    else:
        q, sigma = plan.evaluate(t)[0], t
    seg, cone = link_capsules(cell.arm, q)
    labels = [plan.segments[k].label for k in plan.segment_index(sigma)]

    def arm_traces(k: int) -> list[go.Scatter3d]:
        traces = [
            go.Scatter3d(
                x=seg[k, i, :, 0],
                y=seg[k, i, :, 1],
                z=seg[k, i, :, 2],
                mode="lines+markers",
                line={"color": LINK_COLORS[i], "width": 10},
                marker={"size": 4, "color": "#222"},
                name=f"link {i + 1}",
            )
            for i in range(4)
        ]
        traces.append(
            go.Scatter3d(
                x=[cone[k, 0]],
                y=[cone[k, 1]],
                z=[cone[k, 2]],
                mode="markers",
                marker={"size": 9, "color": CONE_COLOR},
                name="cone",
            )
        )
        for ob in obstacles:
            c = ob.position(t[k]) if bool(ob.active(t[k])) else np.full(3, np.nan)
            traces.append(
                go.Scatter3d(
                    x=[c[0]],
                    y=[c[1]],
                    z=[c[2]],
                    mode="markers",
                    marker={"size": 18, "color": "#e377c2", "opacity": 0.5},
                    name=ob.name,
                )
            )
        return traces

    stations = [(name, cell.station_tcp(name)) for name in cell.stations]
    static = [
        go.Scatter3d(
            x=[p[0] for _, p in stations],
            y=[p[1] for _, p in stations],
            z=[p[2] for _, p in stations],
            mode="markers+text",
            text=[s for s, _ in stations],
            marker={"symbol": "diamond", "size": 5, "color": "#333"},
            name="stations",
        )
    ]
    path_pts = tcp_position(cell.arm, plan.evaluate(np.linspace(0, plan.cycle_time_s, 800))[0])
    static.append(
        go.Scatter3d(
            x=path_pts[:, 0],
            y=path_pts[:, 1],
            z=path_pts[:, 2],
            mode="lines",
            line={"color": "#1f77b4", "width": 2},
            name="TCP path",
        )
    )
    for b in cell.geometry.boxes:
        v = b.vertices()
        static.append(
            go.Mesh3d(
                x=v[:, 0],
                y=v[:, 1],
                z=v[:, 2],
                alphahull=0,
                opacity=0.3,
                color="#999999",
                name=b.name,
            )
        )
    n_static = len(static)
    frames = [
        go.Frame(
            data=arm_traces(k),
            name=f"{k}",
            traces=list(range(n_static, n_static + 5 + len(obstacles))),
            layout={"title": {"text": f"t = {t[k]:.2f} s — {labels[k]}"}},
        )
        for k in range(n)
    ]
    fig = go.Figure(data=static + arm_traces(0), frames=frames)
    steps = [
        {
            "args": [[f"{k}"], {"frame": {"duration": 0, "redraw": True}, "mode": "immediate"}],
            "label": f"{t[k]:.1f}",
            "method": "animate",
        }
        for k in range(n)
    ]
    fig.update_layout(
        title={"text": f"order {' → '.join(plan.order)} on cell {cell.name}"},
        scene={
            "aspectmode": "data",
            "xaxis_title": "x [m]",
            "yaxis_title": "y [m]",
            "zaxis_title": "z [m]",
        },
        updatemenus=[
            {
                "type": "buttons",
                "showactive": False,
                "buttons": [
                    {
                        "label": "Play",
                        "method": "animate",
                        "args": [
                            None,
                            {
                                "frame": {"duration": 1000 / fps, "redraw": True},
                                "fromcurrent": True,
                            },
                        ],
                    },
                    {
                        "label": "Pause",
                        "method": "animate",
                        "args": [
                            [None],
                            {"frame": {"duration": 0, "redraw": False}, "mode": "immediate"},
                        ],
                    },
                ],
            }
        ],
        sliders=[{"steps": steps, "currentvalue": {"prefix": "t [s] = "}}],
    )
    # The page reports itself: its frame count and any JavaScript error, as attributes of
    # <body> (read by the headless-browser test, harmless for users).
    post = (
        "var gd = document.getElementById('{plot_id}');"
        "document.body.setAttribute('data-frames', (gd._transitionData._frames || []).length);"
        "document.body.setAttribute('data-errors', (window.__conebotErrors || []).join(' | '));"
    )
    html = fig.to_html(include_plotlyjs=True, full_html=True, auto_play=False, post_script=post)
    hook = (
        "<script>window.__conebotErrors = []; window.addEventListener('error', function (e) "
        "{ window.__conebotErrors.push(String(e.message)); });</script>"
    )
    html = html.replace("<head>", "<head>" + hook, 1)
    with atomic_path(out) as tmp:
        tmp.write_text(html, "utf-8")
    return out, n
