"""Shared helpers of the tests (fixtures live in conftest.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba.core.config import DISABLE_JIT  # type: ignore[import-untyped]

from conebot import Arm, level_configuration, workspace_excess, wrap_angle
from conebot.cli import main
from conebot.model.shapes import MovingSphere
from conebot.planning import Cell

JIT = not DISABLE_JIT
"""Whether conebot's kernels are compiled in this run (NUMBA_DISABLE_JIT=1 runs their Python
source: .ci/run does so once, so tests that count compiled signatures skip then)."""


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """Run the command line in-process: (exit code, stdout, stderr)."""
    try:
        code = main(list(args))
    except SystemExit as exc:  # argparse usage errors
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def random_level(arm: Arm, rng: np.random.Generator, n: int) -> np.ndarray:
    """n random level configurations (n, 4), wrapped."""
    return wrap_angle(level_configuration(arm, rng.uniform(-math.pi, math.pi, (n, 3))))


def unreachable_targets(arm: Arm, rng: np.random.Generator, n: int) -> np.ndarray:
    """Targets outside the workspace: random points, kept only where the exact distance > 0."""
    P = rng.uniform(-6, 6, (4 * n, 3))
    far = workspace_excess(arm, P) > 1e-6
    # inside the inner hole too (folded-elbow side) for arms with a2 ≠ a3
    return P[far][:n]


def hand_over_station(cell: Cell, station: str) -> MovingSphere:
    """A hand (8 cm sphere) that comes in 0.25 m above a station at t = 1 s, stays until 6 s
    and leaves by 7 s: the 'person in the path' scenario of the SSM tests."""
    pos = cell.station_tcp(station)
    hand = pos + np.array([0.0, 0.0, 0.25])
    away = hand + np.array([0.0, -2.0, 0.0])
    return MovingSphere(
        "hand", 0.08, np.array([0.0, 1.0, 6.0, 7.0]), np.array([away, hand, hand, away])
    )
