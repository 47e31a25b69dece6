"""People as moving spheres, from the three inputs of the brief: constant velocity (two
waypoints), a sphere spec from the command line, a recorded track (a vision system's 30 Hz
log of t, x, y, z). The sphere itself is :class:`conebot.model.shapes.MovingSphere`.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import parse_float
from conebot.errors import ConfigError, InputError
from conebot.model.shapes import MovingSphere

MAX_TRACK_BYTES = 50_000_000
"""Largest track file read [bytes] (about half a day of a 30 Hz track as CSV)."""


def constant_velocity(
    name: str, p0: ArrayLike, p1: ArrayLike, radius: float, t0: float, t1: float
) -> MovingSphere:
    """A sphere moving at constant velocity from p0 at t0 to p1 at t1."""
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise InputError(f"obstacle {name!r}: need t1 > t0, got t0 = {t0}, t1 = {t1}")
    return MovingSphere(name, float(radius), np.array([t0, t1]), np.array([p0, p1], dtype=float))


SPHERE_SPEC = "X0,Y0,Z0:X1,Y1,Z1:R:T0:T1"
"""A sphere moving at constant velocity: from (X0, Y0, Z0) at T0 to (X1, Y1, Z1) at T1 [m, s]."""


def parse_sphere_spec(spec: str, name: str) -> MovingSphere:
    """Parse a sphere spec ``X0,Y0,Z0:X1,Y1,Z1:R:T0:T1`` (metres, seconds).

    Raises:
        InputError: Naming the spec as written, the bad field and what it must be.

    Example:
        >>> parse_sphere_spec("-1,1,2.5:0.5,1,2.5:0.25:0:20", "p").max_speed
        0.075
    """
    parts = spec.split(":")
    fields = ("X0,Y0,Z0", "X1,Y1,Z1", "R", "T0", "T1")
    head = f"sphere spec {spec!r}"
    if len(parts) != 5:
        raise InputError(f"{head}: expected 5 fields {SPHERE_SPEC}, got {len(parts)}")

    def num(text: str, field: str) -> float:
        try:
            return parse_float(text, field)
        except InputError as exc:
            raise InputError(f"{head}: {exc}") from None

    pts = []
    for k in (0, 1):
        xyz = parts[k].split(",")
        if len(xyz) != 3:
            raise InputError(f"{head}: {fields[k]} needs 3 comma-separated numbers")
        pts.append([num(v, fields[k]) for v in xyz])
    r = num(parts[2], "R")
    if r < 0:
        raise InputError(f"{head}: R = {r} must be ≥ 0 (a radius in metres)")
    t0, t1 = num(parts[3], "T0"), num(parts[4], "T1")
    if t1 <= t0:
        raise InputError(f"{head}: T1 = {t1} must be after T0 = {t0}")
    return constant_velocity(name, pts[0], pts[1], r, t0, t1)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_track_csv(path: str | Path, radius: float, name: str | None = None) -> MovingSphere:
    """A recorded track: CSV rows ``t, x, y, z`` (a header row is allowed), in s and m.

    Raises:
        ConfigError: Naming the file and line for a bad row, NaN, or non-increasing time.
    """
    p = Path(path)
    try:
        if p.stat().st_size > MAX_TRACK_BYTES:
            raise ConfigError(
                f"{p}: {p.stat().st_size} bytes; allowed: at most {MAX_TRACK_BYTES} bytes of track"
            )
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ConfigError(f"{p}:{line}: not UTF-8 text (byte {raw[exc.start]:#04x})") from None
    rows: list[list[float]] = []
    lines = text.split("\n")  # newlines only: \f, \v, \x85, \u2028 do not split a row
    for n, line_text in enumerate(lines, 1):
        try:
            row = next(csv.reader([line_text.rstrip("\r")]), [])
        except csv.Error as exc:
            raise ConfigError(f"{p}:{n}: not a CSV row ({exc})") from None
        if not row or all(not c.strip() for c in row):
            continue
        shown = [c if len(c) <= 40 else c[:40] + "…" for c in row[:6]]
        try:
            vals = [float(c) for c in row]
        except ValueError:
            if not rows and all(not _is_number(c) for c in row):
                continue  # a header: no cell is a number

            raise ConfigError(f"{p}:{n}: expected 4 numbers t, x, y, z, got {shown}") from None
        if len(vals) != 4:
            raise ConfigError(f"{p}:{n}: expected 4 numbers t, x, y, z, got {len(vals)}")
        if not all(math.isfinite(v) for v in vals):
            raise ConfigError(f"{p}:{n}: values must be finite, got {shown}")
        if rows and vals[0] <= rows[-1][0]:
            raise ConfigError(f"{p}:{n}: time {vals[0]} does not increase (previous {rows[-1][0]})")
        rows.append(vals)
    if not rows:
        raise ConfigError(f"{p}: no track rows (expected t, x, y, z)")
    if not (math.isfinite(radius) and radius >= 0):
        raise InputError.invalid("radius", radius, "finite and ≥ 0 [m]")
    arr = np.array(rows)
    return MovingSphere(name or p.stem, float(radius), arr[:, 0], arr[:, 1:])
