"""A video of a simulation, rendered offscreen by MuJoCo (needs an OpenGL for no display).

MuJoCo picks its OpenGL from ``MUJOCO_GL`` when it is first imported: ``egl`` (Debian's
libegl1 + Mesa: software rendering works with no GPU and no display) or ``osmesa``
(libosmesa6). The command line sets ``MUJOCO_GL=egl`` when there is no display and the
variable is unset. Frames are written as H.264 MP4 through imageio-ffmpeg.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from conebot._files import atomic_path
from conebot.errors import InputError
from conebot.export.mjcf import mjcf, mujoco_module
from conebot.model.cell import Cell
from conebot.sim.replay import SimResult


class RenderUnavailableError(InputError):
    """MuJoCo could not make an offscreen OpenGL context here."""


DEFAULT_FPS = 20.0
DEFAULT_SIZE = (640, 480)


def render_video(
    result: SimResult,
    cell: Cell,
    path: str | Path,
    *,
    fps: float = DEFAULT_FPS,
    size: tuple[int, int] = DEFAULT_SIZE,
    progress: Callable[[int], Any] | None = None,
) -> int:
    """Render the simulated states to an MP4 at ``fps`` (real time); returns the frame count.

    Raises:
        RenderUnavailableError: No OpenGL context could be made (names MUJOCO_GL's choices).
        InputError: No imageio-ffmpeg, or the file cannot be written.
    """
    mujoco = mujoco_module()
    if not (math.isfinite(fps) and 1 <= fps <= 120):
        raise InputError.invalid("fps", fps, "1..120 frames per second", "argument")
    try:
        import imageio_ffmpeg
    except ImportError:
        raise InputError("a video needs imageio-ffmpeg: pip install 'conebot[viz]'") from None
    model = mujoco.MjModel.from_xml_string(mjcf(cell))
    data = mujoco.MjData(model)
    w, h = size
    try:
        renderer = mujoco.Renderer(model, h, w)
    except Exception as exc:  # the GL backends raise assorted errors
        raise RenderUnavailableError(
            f"MuJoCo cannot render offscreen here ({exc}); set "
            "MUJOCO_GL=egl or MUJOCO_GL=osmesa before starting"
        ) from None
    cam = mujoco.MjvCamera()
    tcps = np.array([cell.station_tcp(s) for s in cell.stations])
    cam.lookat[:] = tcps.mean(axis=0)
    cam.distance = 2.2 * (cell.arm.reach + cell.arm.a4)
    cam.azimuth, cam.elevation = 135.0, -25.0
    n = max(math.floor(float(result.t[-1]) * fps) + 1, 2)
    frame_t = np.linspace(0.0, float(result.t[-1]), n)
    idx = np.clip(np.searchsorted(result.t, frame_t), 0, len(result.t) - 1)
    out = Path(path)
    try:
        with atomic_path(out) as tmp:
            gen = imageio_ffmpeg.write_frames(str(tmp), (w, h), fps=fps, macro_block_size=1)
            gen.send(None)
            for i in idx:
                data.qpos[:] = result.q[i]
                mujoco.mj_kinematics(model, data)
                renderer.update_scene(data, cam)
                gen.send(np.ascontiguousarray(renderer.render()))
                if progress is not None:
                    progress(1)
            gen.close()
    finally:
        renderer.close()
    return n
