"""The command line's one vocabulary: the parser, shared argument groups, value converters.

Every command that takes the same thing takes it with the same flag: ``--arm``/``--cell``
for the model, ``--json``, ``--law``, ``--sphere SPEC`` (repeatable) and ``--track FILE.csv
--radius R`` for people, ``--plot/--animate/--html/--fps/--speed/--size`` for pictures.
The library never names a flag; :func:`flag` adds the flag to a library error.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import sys
from collections.abc import Iterator, Sequence
from typing import Any, NoReturn

import numpy as np

from conebot._validate import MAX_MAGNITUDE, FloatArray, parse_float
from conebot.config import load_arm, load_cell
from conebot.errors import ConfigError, InputError
from conebot.model.arm import Arm, seed_arm
from conebot.model.cell import Cell
from conebot.model.shapes import MovingSphere
from conebot.safety.obstacles import SPHERE_SPEC, load_track_csv, parse_sphere_spec
from conebot.trajectory import LAWS

EXIT_OK, EXIT_UNMET, EXIT_USAGE = 0, 1, 2
EXIT_INTERRUPTED = 130
"""Ctrl-C (SIGINT): 128 + 2, what a shell reports for a command that SIGINT stopped."""

# A word that starts like a negative number is a value, not an option (Python 3.13's rule):
# `--sphere -1,0,1.5:...` and `conebot ik -1e-3 0 1` work without `=`.
_NEGATIVE_NUMBER = re.compile(r"^-\.?\d")


class UsageError(Exception):
    """A command-line value is wrong; printed as one line, exit 2."""


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (plus a pointer to --help), exit 2."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        """Print the message on one line with a pointer to ``--help``; exit 2."""
        sys.stderr.write(f"{self.prog}: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(EXIT_USAGE)


@contextlib.contextmanager
def flag(name: str) -> Iterator[None]:
    """Turn a library InputError/ConfigError raised inside into a usage error naming ``name``."""
    try:
        yield
    except (InputError, ConfigError) as exc:
        raise UsageError(f"{name}: {exc}") from None


# ---------------------------------------------------------------------------------------------
# converters


def floats(values: Sequence[str], n: int, what: str) -> FloatArray:
    """n finite numbers from command-line words; ``what`` names them (``"Q1..Q4"``)."""
    if len(values) != n:
        raise UsageError(f"{what}: expected {n} values, got {len(values)}: {list(values)}")
    out = []
    allowed = f"a finite number, |x| ≤ {MAX_MAGNITUDE:g}"
    with flag(what):
        for i, v in enumerate(values):
            x = parse_float(v, f"value {i + 1}", allowed)
            if abs(x) > MAX_MAGNITUDE:
                raise InputError.invalid(f"value {i + 1}", v, allowed, why="out of range")
            out.append(x)
    return np.array(out)


def joints(values: Sequence[str], deg: bool, what: str = "Q1..Q4") -> FloatArray:
    """Four joint values from the command line, in degrees when ``deg``, to radians."""
    if len(values) != 4:
        raise UsageError(f"{what}: expected 4 joint values, got {len(values)}: {list(values)}")
    q = floats(values, 4, what)
    return np.radians(q) if deg else q


def bounded(kind: type, lo: float, hi: float, unit: str = "") -> Any:
    """An argparse ``type`` accepting ``kind`` values within [lo, hi] (finite)."""

    def convert(text: str) -> Any:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind.__name__}") from None
        if not (lo <= v <= hi):  # also false for NaN
            raise argparse.ArgumentTypeError(f"{text!r} is outside {lo:g}..{hi:g}{unit}")
        return v

    convert.__name__ = kind.__name__
    return convert


# ---------------------------------------------------------------------------------------------
# shared argument groups


def add_json(p: argparse.ArgumentParser) -> None:
    """``--json``: print strict JSON instead of text."""
    p.add_argument("--json", action="store_true", help="print strict JSON (no NaN/Infinity)")


def add_model(p: argparse.ArgumentParser) -> None:
    """``--arm FILE`` or ``--cell FILE|NAME`` (its arm); default: the paper's arm."""
    g = p.add_mutually_exclusive_group()
    g.add_argument("--arm", metavar="FILE", help="arm TOML file with an [arm] table")
    g.add_argument("--cell", metavar="CELL", help="use this cell's arm (file or shipped name)")


def add_cell(p: argparse.ArgumentParser) -> None:
    """``--cell CELL``: a cell TOML file or a shipped cell's name; default ``default``."""
    p.add_argument(
        "--cell",
        default="default",
        metavar="CELL",
        help="cell TOML file, or a shipped cell: default (the paper's), compact, counter",
    )


def add_law(p: argparse.ArgumentParser) -> None:
    """``--law``: one of the time laws; default the strongest the cell's limits need."""
    p.add_argument(
        "--law",
        choices=list(LAWS),
        default=None,
        help="time law (default: the strongest the cell's limits need)",
    )


def add_joints(p: argparse.ArgumentParser) -> None:
    """Four joint angles ``Q1..Q4`` (radians, or degrees with ``--deg``)."""
    p.add_argument("q", nargs="*", metavar="Q", help="four joint angles q1 q2 q3 q4 (rad)")
    p.add_argument("--deg", action="store_true", help="joint angles are in degrees")


def add_people(p: argparse.ArgumentParser, *, alias: bool = False) -> None:
    """``--sphere SPEC`` (repeatable; ``--obstacle`` too where ``alias``), ``--track --radius``."""
    names = ("--sphere", "--obstacle") if alias else ("--sphere",)
    p.add_argument(
        *names,
        dest="sphere",
        action="append",
        metavar="SPEC",
        help=f"a person as a sphere moving at constant velocity, {SPHERE_SPEC} "
        "(m, m, m, s, s); repeatable",
    )
    p.add_argument("--track", metavar="FILE.csv", help="a recorded track: rows t, x, y, z")
    p.add_argument(
        "--radius", type=bounded(float, 0.0, 10.0, " m"), help="radius of the --track sphere [m]"
    )


def add_pictures(p: argparse.ArgumentParser) -> None:
    """``--plot``, ``--animate``, ``--html`` and their ``--fps/--speed/--size``."""
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="joint profiles (and FILE_tcp.png: TCP path, cone acceleration)",
    )
    p.add_argument("--animate", metavar="FILE.gif|FILE.mp4", help="animate the whole cycle")
    p.add_argument("--html", metavar="FILE.html", help="self-contained interactive 3-D viewer")
    p.add_argument(
        "--fps",
        type=bounded(float, 1, 120),
        default=None,
        help="animation frames per second, 1..120 (default 20)",
    )
    p.add_argument(
        "--speed",
        type=bounded(float, 0.01, 100),
        default=None,
        help="animation speed-up, 0.01..100 (default 1 = real time)",
    )
    p.add_argument("--size", metavar="WxH", help="picture size in pixels, e.g. 800x600")


# ---------------------------------------------------------------------------------------------
# what the groups give


def arm_from(args: argparse.Namespace) -> Arm:
    """The arm named by ``--arm`` or ``--cell``, else the paper's arm."""
    if args.arm is not None:
        with flag("--arm"):
            return load_arm(args.arm)
    if getattr(args, "cell", None) is not None:
        return cell_from(args).arm
    return seed_arm()


def cell_from(args: argparse.Namespace) -> Cell:
    """The cell named by ``--cell``; a bad file or name becomes a usage error."""
    with flag("--cell"):
        return load_cell(args.cell)


def people_from(args: argparse.Namespace) -> list[MovingSphere]:
    """The people given by ``--sphere`` and ``--track``/``--radius``."""
    people = []
    for k, spec in enumerate(args.sphere or []):
        with flag("--sphere"):
            people.append(parse_sphere_spec(spec, f"person{k + 1}"))
    if args.track is not None:
        if args.radius is None:
            raise UsageError("--track needs --radius R (the sphere radius in metres)")
        with flag("--track"):
            people.append(load_track_csv(args.track, args.radius))
    elif args.radius is not None:
        raise UsageError("--radius only applies with --track FILE.csv")
    return people


def size_from(text: str | None, default: tuple[int, int]) -> tuple[int, int]:
    """``--size WxH`` as (width, height) in pixels, or ``default`` when not given."""
    if text is None:
        return default
    from conebot.viz.scene import parse_size

    with flag("--size"):
        return parse_size(text)
