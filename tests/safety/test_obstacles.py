"""People as moving spheres: specs and recorded tracks."""

from __future__ import annotations

import numpy as np
import pytest

from conebot import InputError
from conebot.safety.obstacles import load_track_csv, parse_sphere_spec


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("1,2", "expected 5 fields"),
        ("0,0:1,1,1:0.1:0:1", "X0,Y0,Z0 needs 3"),
        ("0,0,0:1,1,1:-0.2:0:1", "R = -0.2 must be ≥ 0"),
        ("0,0,0:1,1,x:0.1:0:1", "X1,Y1,Z1 = 'x' is not a number"),
        ("0,0,0:1,1,1:0.1:2:1", "T1 = 1.0 must be after T0 = 2.0"),
        ("0,0,0:1,1,1:nan:0:1", "R = 'nan' is not finite"),
    ],
)
def test_bad_sphere_specs(spec: str, match: str) -> None:
    with pytest.raises(InputError, match=match):
        parse_sphere_spec(spec, "s")


def test_tracks(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from conebot import ConfigError

    p = tmp_path / "t.csv"
    p.write_text("t,x,y,z\n0,0,0,1\n0.0333,0.05,0,1\n0.0667,0.1,0,1\n")
    tr = load_track_csv(p, 0.1)
    np.testing.assert_allclose(tr.position(0.05), [0.075, 0, 1], atol=1e-3)
    assert tr.max_speed == pytest.approx(0.05 / 0.0334, rel=1e-2)
    p.write_text("0,0,0,1\n0.1,0,0,1\n0.1,1,0,1\n")
    with pytest.raises(ConfigError, match=r"t\.csv:3: time 0\.1 does not increase"):
        load_track_csv(p, 0.1)
    p.write_text("0,0,0,1\n0.1,nan,0,1\n")
    with pytest.raises(ConfigError, match=r"t\.csv:2: values must be finite"):
        load_track_csv(p, 0.1)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"t,x,y,z\n0,0,0,1\n0.5,0,\xff,1\n", r"track\.csv:3: not UTF-8 text \(byte 0xff\)"),
        (b"0,0,0,1\n" + b"1" * 200_000 + b",0,0,1\n", r"track\.csv:2: (not a CSV row|values must)"),
        (b'0,0,0,1\n"1,0,0,1\n', r"track\.csv:2"),
        (b"0,0,0,1\n1,0,0,1e999\n", r"track\.csv:2: values must be finite"),
        (b"0,0,0,1\f1,0,0,1\n", r"track\.csv:1: expected 4 numbers"),
        (b"0,0,0,1\n0.001,100,0,1\n", r"speed 100000 m/s .* allowed: ≤ 20 m/s"),
    ],
)
def test_bad_tracks_are_refused_with_file_and_line(
    tmp_path,
    content: bytes,
    match: str,  # type: ignore[no-untyped-def]
) -> None:
    from conebot import ConfigError

    p = tmp_path / "track.csv"
    p.write_bytes(content)
    with pytest.raises((ConfigError, InputError), match=match):
        load_track_csv(p, 0.2)


def test_absurd_sphere_specs_are_refused() -> None:
    """Bug (issue 10): 0,0,0:1,1,1:0.1:0:1e-300 (1.7e300 m/s) ran for minutes."""
    with pytest.raises(InputError, match=r"speed .* allowed: ≤ 20 m/s"):
        parse_sphere_spec("0,0,0:1,1,1:0.1:0:1e-300", "p")
    with pytest.raises(InputError, match=r"times must lie within"):
        parse_sphere_spec("0,0,0:0,0,0:0.1:0:1e9", "p")
