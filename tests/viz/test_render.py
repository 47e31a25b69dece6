"""Still pictures: formats, sizes, what they show."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from PIL import Image

from conebot.config import default_cell
from conebot.planning.planner import plan_order
from tests.helpers import run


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
        (
            ("show", "0", "0", "0", "0", "-o", "a.png", "--size", "big"),
            "--size: size = 'big' is invalid; allowed: WIDTHxHEIGHT",
        ),
        (("order", "mango", "--animate", "cycle.avi"), "unsupported format .avi"),
        (("order", "mango", "--animate", "c.gif", "--fps", "0"), "--fps: '0' is outside 1..120"),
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


def test_the_library_never_switches_the_matplotlib_backend(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """Bug (issue 9): five functions called matplotlib.use('Agg'), which breaks Jupyter."""
    import matplotlib

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("the library called matplotlib.use")

    monkeypatch.setattr(matplotlib, "use", refuse)
    from conebot.viz.animate import animate_cycle
    from conebot.viz.html import write_html
    from conebot.viz.render import plot_arm, plot_profiles, plot_tcp, plot_workspace, save_figure

    cell = default_cell()
    plan = plan_order(["mango"], cell)
    for fig in (
        plot_arm(cell, cell.station("mango").q),
        plot_profiles(plan, cell),
        plot_tcp(plan, cell),
        plot_workspace(cell, resolution=40),
    ):
        save_figure(fig, tmp_path / "x.png")
    animate_cycle(plan, cell, tmp_path / "c.gif", fps=1, size=(200, 160))
    write_html(plan, cell, tmp_path / "v.html", fps=1)


def test_pictures_draw_into_the_callers_axes() -> None:
    from matplotlib.figure import Figure

    from conebot.viz.render import plot_arm, plot_profiles, plot_workspace

    cell = default_cell()
    fig = Figure()
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    assert plot_arm(cell, cell.station("cone").q, ax=ax3) is fig
    assert len(ax3.lines) >= 4  # the four links
    assert plot_workspace(cell, ax=ax2, resolution=30) is fig and ax2.collections
    fig2 = Figure()
    axes = fig2.subplots(3, 1)
    assert plot_profiles(plan_order(["mango"], cell), cell, axes=axes) is fig2
    assert all(len(a.lines) >= 4 for a in axes)
