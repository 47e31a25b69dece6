"""``conebot show`` and ``workspace``, and the pictures of ``conebot order``.

The only place that chooses a matplotlib backend: figures are drawn by :mod:`conebot.viz`
into pyplot-free figures and saved with the Agg renderer.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from conebot.cli.args import (
    EXIT_OK,
    UsageError,
    add_cell,
    add_joints,
    cell_from,
    flag,
    joints,
    size_from,
)
from conebot.cli.output import say
from conebot.model.shapes import MovingSphere
from conebot.planning import Cell, Plan
from conebot.safety import SafePlan

DEFAULT_FPS, DEFAULT_SPEED = 20.0, 1.0


def _viz() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise UsageError("pictures need the viz extra: pip install 'conebot[viz]'") from None
    matplotlib.use("Agg")  # the command line draws off-screen; the library never chooses
    import conebot.viz.render as render

    return render


def check_picture_flags(args: argparse.Namespace) -> None:
    """Refuse picture options that mean nothing without the picture they tune."""
    if (args.fps is not None or args.speed is not None) and not args.animate:
        raise UsageError("--fps and --speed only apply with --animate FILE.gif|FILE.mp4")
    if args.size is not None and not (args.plot or args.animate):
        raise UsageError("--size only applies with --plot or --animate")
    size_from(args.size, (0, 0))  # validate it now, before any planning


def order_pictures(
    args: argparse.Namespace,
    plan: Plan,
    cell: Cell,
    people: list[MovingSphere],
    safe: SafePlan | None,
) -> list[str]:
    """Write the pictures ``order`` was asked for; returns their paths."""
    out: list[str] = []
    if not (args.plot or args.animate or args.html):
        return out
    if args.plot:
        render = _viz()
        with flag("--plot"):
            fig = render.plot_profiles(plan, cell, size=size_from(args.size, (1100, 900)))
            p = render.save_figure(fig, args.plot)
            companion = p.with_name(p.stem + "_tcp" + p.suffix)
            render.save_figure(render.plot_tcp(plan, cell), companion)
        out += [str(p), str(companion)]
    if args.animate:
        _viz()
        from tqdm import tqdm

        from conebot.viz.animate import animate_cycle

        def bar(it: Any, total: int) -> Any:
            return tqdm(
                it, total=total, desc="rendering", unit="frame", file=sys.stderr, disable=None
            )

        fps = args.fps if args.fps is not None else DEFAULT_FPS
        speed = args.speed if args.speed is not None else DEFAULT_SPEED
        with flag("--animate"):
            size = size_from(args.size, (640, 560))
            path, _ = animate_cycle(
                plan,
                cell,
                args.animate,
                fps=fps,
                speed=speed,
                obstacles=people,
                safe=safe,
                size=size,
                progress=bar,
            )
        out.append(str(path))
    if args.html:
        try:
            import plotly  # noqa: F401
        except ImportError:
            raise UsageError("--html needs plotly: pip install 'conebot[viz]'") from None
        from conebot.viz.html import write_html

        with flag("--html"):
            path, _ = write_html(plan, cell, args.html, obstacles=people, safe=safe)
        out.append(str(path))
    return out


def cmd_show(args: argparse.Namespace) -> int:
    """``conebot show Q1 Q2 Q3 Q4 -o FILE``: a still 3-D view of the arm in its cell."""
    cell = cell_from(args)
    q = joints(args.q, args.deg)
    size = size_from(args.size, (800, 700))
    render = _viz()
    with flag("-o"):
        render.check_output(args.output)
        path = render.save_figure(
            render.plot_arm(cell, q, size=size, frames=args.frames), args.output
        )
    say(f"wrote {path}")
    return EXIT_OK


def cmd_workspace(args: argparse.Namespace) -> int:
    """``conebot workspace -o FILE``: the workspace coloured by singularity margin."""
    cell = cell_from(args)
    size = size_from(args.size, (900, 750))
    render = _viz()
    with flag("-o"):
        render.check_output(args.output)
        resolution = min(300, max(60, size[0] // 3))  # grid points: no finer than the pixels
        fig = render.plot_workspace(cell, size=size, resolution=resolution)
        path = render.save_figure(fig, args.output)
    say(f"wrote {path}")
    return EXIT_OK


def register(sub: Any) -> None:
    """Add ``show`` and ``workspace`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "show",
        help="draw the arm at a configuration in its cell (PNG, SVG, PDF, JPEG)",
        description="Draw the arm in 3-D: links in their own colours, joints, the cone, the "
        "cell's stations, boxes and floor, optional DH frame triads; equal axis scaling.",
        epilog="examples:\n  conebot show 30 20 40 0 --deg --frames -o arm.png\n"
        "  conebot show 0 0.3 0.6 0 --cell compact -o compact.svg --size 1200x900",
    )
    add_joints(p)
    p.add_argument("--frames", action="store_true", help="draw the DH frame triads")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="image to write")
    add_cell(p)
    p.add_argument("--size", metavar="WxH", help="picture size in pixels (default 800x700)")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser(
        "workspace",
        help="map of the level-cone workspace coloured by singularity margin",
        description="The reachable region of the TCP with the cone level, in the arm's "
        "vertical plane, coloured by the best singularity margin over the IK branches, with "
        "the singular sets and the stations.",
        epilog="examples:\n  conebot workspace -o map.png\n"
        "  conebot workspace --cell compact -o compact-map.pdf",
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="image to write")
    add_cell(p)
    p.add_argument("--size", metavar="WxH", help="picture size in pixels (default 900x750)")
    p.set_defaults(func=cmd_workspace)
