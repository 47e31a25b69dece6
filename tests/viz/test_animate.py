"""Animations: MP4 through imageio-ffmpeg."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import run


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
