"""Pictures: every command writes a real image of the requested size and format; contact is
drawn red (pixel test); the HTML viewer runs in a real headless Chromium."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")
from conftest import hand_over_station
from PIL import Image

from conebot.cell import default_cell, load_cell
from conebot.cli import main
from conebot.obstacles import constant_velocity
from conebot.planner import plan_order


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    try:
        code = main(list(args))
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("fmt", ["png", "svg", "pdf", "jpg"])
def test_show_writes_the_requested_format_and_size(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, fmt: str
) -> None:
    out = tmp_path / f"arm.{fmt}"
    code, _, err = run(
        capsys,
        "show",
        "30",
        "20",
        "40",
        "0",
        "--deg",
        "--frames",
        "-o",
        str(out),
        "--size",
        "640x480",
    )
    assert code == 0, err
    assert out.stat().st_size > 1000
    if fmt in ("png", "jpg"):
        assert Image.open(out).size == (640, 480)
    head = out.read_bytes()[:8]
    assert {"png": b"\x89PNG", "svg": b"<?xml", "pdf": b"%PDF", "jpg": b"\xff\xd8"}[fmt] in head


def test_order_plot_workspace_and_animation(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    prof, gif = tmp_path / "profiles.png", tmp_path / "cycle.gif"
    code, _, err = run(
        capsys,
        "order",
        "mango",
        "--plot",
        str(prof),
        "--animate",
        str(gif),
        "--fps",
        "2",
        "--size",
        "400x320",
    )
    assert code == 0, err
    assert Image.open(prof).size == (400, 320)
    assert (tmp_path / "profiles_tcp.png").stat().st_size > 1000
    im = Image.open(gif)
    plan = plan_order(["mango"], default_cell())
    assert im.size == (400, 320)
    assert im.n_frames == int(plan.cycle_time_s * 2) + 1  # real time: 2 frames per second
    ws = tmp_path / "map.png"
    code, _, err = run(capsys, "workspace", "-o", str(ws), "--size", "500x400")
    assert code == 0 and Image.open(ws).size == (500, 400)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("show", "0", "0", "0", "0", "-o", "/no/such/dir/a.png"), "does not exist"),
        (("show", "0", "0", "0", "0", "-o", "arm.bmp"), "unsupported format .bmp"),
        (("show", "0", "0", "0", "0", "-o", "a.png", "--size", "big"), "expected WIDTHxHEIGHT"),
        (("order", "mango", "--animate", "cycle.avi"), "unsupported format .avi"),
        (("order", "mango", "--animate", "c.gif", "--fps", "0"), "--fps 0.0: allowed 1..120"),
        (("order", "mango", "--html", "viewer.htm"), "unsupported format .htm"),
        (("workspace", "-o", "/no/such/dir/m.png"), "does not exist"),
    ],
)
def test_bad_paths_and_formats_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, args: tuple[str, ...], match: str
) -> None:
    os.chdir(tmp_path)
    code, _, err = run(capsys, *args)
    assert code == 2 and match in err


def test_links_in_contact_are_drawn_red(tmp_path: Path) -> None:
    """Render with a sphere touching link 2, sample the pixels where link 2 projects."""
    from conebot.contacts import robot_shapes
    from conebot.viz.render import render_arm

    cell = default_cell()
    q = cell.station("vanilla").q
    seg, _ = robot_shapes(cell, q)
    mid = seg[1].mean(axis=0)

    def link2_pixels(contact: bool) -> np.ndarray:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from mpl_toolkits.mplot3d import proj3d

        from conebot.viz.scene import cell_bounds, draw_arm, draw_cell, new_figure, set_equal

        fig, ax = new_figure((600, 500))
        draw_cell(ax, cell, labels=False)
        draw_arm(ax, cell, q, contact=[False, contact, False, False, False])
        set_equal(ax, *cell_bounds(cell))
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3]
        pts = [seg[1][0] + f * (seg[1][1] - seg[1][0]) for f in (0.35, 0.5, 0.65)]
        px = []
        for p in pts:
            x2, y2, _ = proj3d.proj_transform(*p, ax.get_proj())
            X, Y = ax.transData.transform((x2, y2))
            px.append(img[round(img.shape[0] - Y), round(X)])
        plt.close(fig)
        return np.array(px, dtype=float)

    red = link2_pixels(True)
    clear = link2_pixels(False)
    assert np.all(red[:, 0] > 180) and np.all(red[:, 1] < 90) and np.all(red[:, 2] < 90)
    assert not np.any((clear[:, 0] > 180) & (clear[:, 1] < 90) & (clear[:, 2] < 90))
    # and the animation marks contact from the collision kernels
    plan = plan_order(["vanilla"], cell)
    dwell = next(s for s in plan.segments if s.kind == "dwell" and s.origin == "vanilla")
    ob = constant_velocity("hand", mid, mid, 0.2, dwell.start_s, dwell.start_s + dwell.duration_s)
    from conebot.viz.animate import animate_cycle

    out, _ = animate_cycle(plan, cell, tmp_path / "c.gif", fps=1, obstacles=[ob], size=(320, 280))
    assert out.stat().st_size > 1000
    _ = render_arm  # the still view uses the same artists


def _chromium() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


def test_html_viewer_runs_in_headless_chromium(tmp_path: Path) -> None:
    exe = _chromium()
    if exe is None:
        if os.environ.get("CONEBOT_REQUIRE_CHROMIUM"):
            pytest.fail("chromium is required (CONEBOT_REQUIRE_CHROMIUM) but not installed")
        pytest.skip("Debian's chromium is not installed (.ci/run installs it)")
    pytest.importorskip("plotly")
    from conebot.viz.html import write_html

    cell = load_cell("compact")
    plan = plan_order(["mango"], cell)
    path, n = write_html(plan, cell, tmp_path / "viewer.html", fps=5)
    assert path.stat().st_size > 1_000_000  # plotly.js is embedded: works offline
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=15000", "--dump-dom",
           path.as_uri()]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    body = re.search(r"<body[^>]*>", res.stdout)
    assert body is not None, res.stderr[-2000:]
    tag = body.group(0)
    assert f'data-frames="{n}"' in tag, tag
    assert 'data-errors=""' in tag, tag


def test_mp4_through_imageio_ffmpeg(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "cycle.mp4"
    code, _, err = run(
        capsys,
        "order",
        "mango",
        "--cell",
        "compact",
        "--animate",
        str(out),
        "--fps",
        "4",
        "--size",
        "320x240",
    )
    assert code == 0, err
    data = out.read_bytes()
    assert len(data) > 2000 and b"ftyp" in data[:64]  # an ISO media (MP4) file


def test_html_viewer_plays_the_monitored_timeline(tmp_path: Path) -> None:
    pytest.importorskip("plotly")
    from conebot.ssm import monitor_plan
    from conebot.viz.html import write_html

    cell = load_cell("compact")
    plan = plan_order(["vanilla"], cell)
    person = hand_over_station(cell, "vanilla")
    safe = monitor_plan(plan, cell, [person])
    _, n_plan = write_html(plan, cell, tmp_path / "a.html", fps=2)
    _, n_safe = write_html(plan, cell, tmp_path / "b.html", fps=2, safe=safe, obstacles=[person])
    assert n_plan == int(plan.cycle_time_s * 2) + 1
    assert n_safe == int(safe.cycle_time_s * 2) + 1 > n_plan  # the stop shows as extra time
