"""Order-cycle animation: GIF (Pillow) or MP4 (ffmpeg), real plan time, artists reused."""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from conebot._files import atomic_path
from conebot.errors import InputError
from conebot.model.cell import Cell
from conebot.model.segment_distance import capsule_sphere_distance
from conebot.model.shapes import MovingSphere, link_capsules
from conebot.safety.safe_plan import SafePlan
from conebot.trajectory.plan import Plan
from conebot.viz.render import check_output
from conebot.viz.scene import (
    CONE_COLOR,
    CONTACT_COLOR,
    LINK_COLORS,
    cell_bounds,
    draw_arm,
    draw_cell,
    draw_path,
    new_figure,
    set_equal,
    update_arm,
)

ANIMATION_FORMATS = (".gif", ".mp4")
SPHERE_COLOR = "#e377c2"
TRAIL_COLOR = "#1f77b4"
PALETTE_COLORS = (*LINK_COLORS, CONTACT_COLOR, CONE_COLOR, SPHERE_COLOR, TRAIL_COLOR)


def _sphere_lines(center: np.ndarray, r: float, n: int = 24) -> list[np.ndarray]:
    th = np.linspace(0, 2 * math.pi, n)
    c, s = np.cos(th), np.sin(th)
    z = np.zeros_like(th)
    return [center + r * np.stack(v, axis=1) for v in ((c, s, z), (c, z, s), (z, c, s))]


def _ffmpeg() -> str | None:
    try:
        import imageio_ffmpeg

        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except Exception:
        return shutil.which("ffmpeg")


def animate_cycle(
    plan: Plan,
    cell: Cell,
    path: str | Path,
    *,
    fps: float = 20.0,
    speed: float = 1.0,
    obstacles: Sequence[MovingSphere] = (),
    safe: SafePlan | None = None,
    size: tuple[int, int] = (640, 560),
    progress: Callable[[Any, int], Any] | None = None,
) -> tuple[Path, int]:
    """Render the whole cycle; returns the file and the number of frames.

    Time in the animation is real time (plan time, or the monitored time when ``safe`` is
    given) divided by ``speed``: a 40 s cycle at 20 fps and speed 1 is 800 frames. Links turn
    red while in contact with a sphere, or (with ``safe``) while a person is inside the
    protective separation distance.
    """
    out = check_output(path, ANIMATION_FORMATS)
    check_animation_args(fps, speed)
    with atomic_path(out) as tmp:
        n = _render(
            plan,
            cell,
            tmp,
            fps=fps,
            speed=speed,
            obstacles=obstacles,
            safe=safe,
            size=size,
            progress=progress,
        )
    return out, n


FPS_RANGE = (1.0, 120.0)
SPEED_RANGE = (0.01, 100.0)


def check_animation_args(fps: float, speed: float) -> None:
    """Validate frames per second and speed-up; raises InputError naming the bad one."""
    if not (math.isfinite(fps) and FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise InputError.invalid("fps", fps, "1..120 frames per second")
    if not (math.isfinite(speed) and SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]):
        raise InputError.invalid("speed", speed, "0.01..100 (1 = real time)")


def _render(
    plan: Plan,
    cell: Cell,
    out: Path,
    *,
    fps: float,
    speed: float,
    obstacles: Sequence[MovingSphere],
    safe: SafePlan | None,
    size: tuple[int, int],
    progress: Callable[[Any, int], Any] | None,
) -> int:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    sink: _Sink = _Mp4Sink(out, fps) if out.suffix.lower() == ".mp4" else _GifSink(out, fps)
    duration = safe.cycle_time_s if safe is not None else plan.cycle_time_s
    n = max(math.floor(duration / speed * fps) + 1, 2)
    t = np.linspace(0.0, duration, n)
    if safe is not None:
        q, sigma = safe.configuration_at(t)
    else:
        sigma = t
        q = plan.evaluate(t)[0]
    seg, cone = link_capsules(cell.arm, q)
    g = cell.geometry
    red = np.zeros((n, 5), dtype=bool)
    for ob in obstacles:
        c = ob.position(t)
        act = ob.active(t)
        for i in range(4):
            d = capsule_sphere_distance(seg[:, i, 0], seg[:, i, 1], g.link_radius[i], c, ob.radius)
            red[:, i] |= act & (d <= 0)
        red[:, 4] |= act & (capsule_sphere_distance(cone, cone, g.cone_radius, c, ob.radius) <= 0)
    if safe is not None:
        inside = np.interp(t, safe.t, (safe.separation_m < safe.protective_m).astype(float)) > 0.5
        red |= inside[:, None]
    labels = [plan.segments[k].label for k in plan.segment_index(sigma)]

    fig, ax = new_figure(size, dpi=80)
    FigureCanvasAgg(fig)  # a canvas of its own: no pyplot, no backend switch
    draw_cell(ax, cell)
    if any("via" in (sg.origin, sg.target) for sg in plan.moves):
        draw_path(ax, plan, cell)  # show where the detours go
    art = draw_arm(ax, cell, q[0], contact=red[0])
    trail = ax.plot([], [], [], color=TRAIL_COLOR, lw=1.0, alpha=0.8)[0]
    sphere_art = [
        [ax.plot([], [], [], color=SPHERE_COLOR, lw=1.0)[0] for _ in range(3)] for _ in obstacles
    ]
    extra = [o.points for o in obstacles]
    lo, hi = cell_bounds(cell, [p for pts in extra for p in pts])
    set_equal(ax, lo, hi)
    title = fig.text(0.5, 0.97, "", ha="center", va="top", fontsize=10)
    dynamic = [*art.links, art.joints, art.cone, trail, *[a for ls in sphere_art for a in ls]]
    # The view is fixed: draw everything static once, then per frame restore that background
    # and draw only the moving artists (the 3-D axes' ticks and labels are the slow part).
    for a in dynamic:
        a.set_visible(False)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    for a in dynamic:
        a.set_visible(True)
    frames_iter: Any = range(n)
    if progress is not None:
        frames_iter = progress(frames_iter, n)
    try:
        for k in frames_iter:
            fig.canvas.restore_region(background)
            update_arm(art, cell, q[k], contact=red[k])
            trail.set_data_3d(*cone[: k + 1].T)
            for ob, lines in zip(obstacles, sphere_art, strict=True):
                pts_k = (
                    _sphere_lines(ob.position(t[k]), ob.radius) if bool(ob.active(t[k])) else None
                )
                for m, ln in enumerate(lines):
                    ln.set_data_3d(*(pts_k[m].T if pts_k is not None else ([], [], [])))
            title.set_text(f"t = {t[k]:6.2f} s   {labels[k]}")
            for a in dynamic:
                ax.draw_artist(a)
            fig.draw_artist(title)
            sink.add(np.asarray(fig.canvas.buffer_rgba())[..., :3])
        sink.close()
    except OSError as exc:
        raise InputError(f"{out}: cannot write ({exc.strerror or exc})") from None
    return n


class _Sink:
    def add(self, rgb: np.ndarray) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def close(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError


class _GifSink(_Sink):
    """GIF through Pillow: one adaptive palette from the first frame, then nearest-colour
    mapping (fast) for every frame."""

    def __init__(self, path: Path, fps: float) -> None:
        self.path, self.fps = path, fps
        self.frames: list[Any] = []
        self.palette: Any = None

    def add(self, rgb: np.ndarray) -> None:
        from PIL import Image

        im = Image.fromarray(np.ascontiguousarray(rgb))
        if self.palette is None:
            # the first frame plus swatches of every colour that may appear later
            sw = np.array(
                [[int(c[i : i + 2], 16) for i in (1, 3, 5)] for c in PALETTE_COLORS], dtype=np.uint8
            )
            strip = np.repeat(
                np.repeat(sw[None, :, :], 40, axis=0), rgb.shape[1] // len(sw) + 1, axis=1
            )[:, : rgb.shape[1]]
            src = Image.fromarray(np.ascontiguousarray(np.concatenate([rgb, strip], axis=0)))
            self.palette = src.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        self.frames.append(im.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def close(self) -> None:
        self.frames[0].save(
            self.path,
            save_all=True,
            append_images=self.frames[1:],
            duration=round(1000 / self.fps),
            loop=0,
            optimize=False,
        )


class _Mp4Sink(_Sink):
    """MP4 (H.264) through imageio-ffmpeg, or an ffmpeg on the PATH."""

    def __init__(self, path: Path, fps: float) -> None:
        self.path, self.fps = path, fps
        self.gen: Any = None
        if _ffmpeg() is None:
            raise InputError(
                f"{path}: MP4 needs ffmpeg (pip install imageio-ffmpeg, or an ffmpeg on the "
                "PATH); write a .gif instead"
            )

    def add(self, rgb: np.ndarray) -> None:
        if self.gen is None:
            import imageio_ffmpeg

            h, w = rgb.shape[:2]
            self.gen = imageio_ffmpeg.write_frames(
                str(self.path), (w, h), fps=self.fps, macro_block_size=1, quality=7
            )
            self.gen.send(None)
        self.gen.send(np.ascontiguousarray(rgb).tobytes())

    def close(self) -> None:
        if self.gen is not None:
            self.gen.close()
