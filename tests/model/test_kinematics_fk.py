"""Batched FK keeps its exact bits: a frozen copy of the kernel pins them (issue 12).

``_old_fk`` is a frozen copy of ``conebot.fk``'s batched path (with ``planar.sincos``,
``cos_sin`` and ``tail_sums``) as of commit 359b7b5. A faster rewrite (in-place ufuncs,
folded signs, another chunk size, a compiled kernel) must give the same bit patterns
(``view(uint64)``) on these inputs, so a changed rounding or a flipped sign of zero fails.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot import Arm, fk
from conebot.model.kinematics import CHUNK

OLD_CHUNK = 8192


# Frozen oracle: src/conebot/model/kinematics.py at 359b7b5, verbatim but for names: fk's
# batched path, with sincos, cos_sin and tail_sums from src/conebot/model/planar.py.
def _old_sincos(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.tan(0.5 * x)
    k = 2.0 / (1.0 + t * t)
    return k - 1.0, t * k


def _old_cos_sin(arm: Arm, q: np.ndarray) -> tuple[np.ndarray, ...]:
    q2 = q[..., 1]
    p3 = q2 + q[..., 2] - arm.gamma
    c1, s1 = _old_sincos(q[..., 0])
    cq2, sq2 = _old_sincos(q2)
    c3, s3 = _old_sincos(p3)
    c4, s4 = _old_sincos(p3 + q[..., 3])
    return (c1, s1, -sq2, cq2, c3, s3, c4, s4)


def _old_fk_into(arm: Arm, q: np.ndarray, out: np.ndarray, buf: np.ndarray) -> None:
    c1, s1, c2, s2, c3, s3, c4, s4 = _old_cos_sin(arm, q)
    r4, h4 = arm.a4 * c4, arm.a4 * s4
    r34, h34 = arm.a3 * c3 + r4, arm.a3 * s3 + h4
    rho, hs = arm.a2 * c2 + r34, arm.a2 * s2 + h34
    h = arm.d1 + hs
    ns4 = -s4
    np.multiply(c1, c4, out=buf[0])
    np.multiply(c1, ns4, out=buf[1])
    buf[2] = s1
    np.multiply(c1, rho, out=buf[3])
    np.multiply(s1, c4, out=buf[4])
    np.multiply(s1, ns4, out=buf[5])
    np.negative(c1, out=buf[6])
    np.multiply(s1, rho, out=buf[7])
    buf[8] = s4
    buf[9] = c4
    buf[11] = h
    out.reshape(-1, 16)[:] = buf.T


def _old_fk(arm: Arm, q: np.ndarray) -> np.ndarray:
    """The batched path of the old ``fk`` (q of shape (..., 4), at least 2-D)."""
    flat = np.asarray(q, dtype=np.float64).reshape(-1, 4)
    n = flat.shape[0]
    out = np.empty((n, 4, 4))
    buf = np.zeros((16, min(n, OLD_CHUNK)))
    buf[15] = 1.0
    for start in range(0, n, OLD_CHUNK):
        stop = min(start + OLD_CHUNK, n)
        _old_fk_into(arm, flat[start:stop], out[start:stop], buf[:, : stop - start])
    return out.reshape(*np.shape(q)[:-1], 4, 4)


def _same_bits(a: np.ndarray, b: np.ndarray) -> None:
    assert a.shape == b.shape and a.dtype == b.dtype == np.float64
    diff = np.flatnonzero(a.view(np.uint64) != b.view(np.uint64))
    assert diff.size == 0, f"{diff.size} entries differ, first at {diff[0]}: {a.flat[diff[0]]!r}"


SPECIAL = np.array(
    [
        0.0,
        -0.0,
        math.pi / 2,
        -math.pi / 2,
        math.pi,
        -math.pi,
        2 * math.pi,
        1e-300,
        5e-324,
        -1e-17,
        1e-8,
        0.7853981633974483,
    ]
)


def _inputs(rng: np.random.Generator) -> dict[str, np.ndarray]:
    n = 2 * CHUNK + 37  # two full chunks and a short one
    grid = np.stack(np.meshgrid(SPECIAL, SPECIAL, SPECIAL, SPECIAL, indexing="ij"), -1)
    wide = rng.uniform(-1e6, 1e6, (n, 4))
    wide[::3] = 1e6 * rng.choice([-1.0, 1.0], (len(wide[::3]), 4))  # the largest allowed q
    tiny = rng.uniform(-1e-9, 1e-9, (500, 4)) * 10.0 ** rng.integers(-300, 0, (500, 4))
    strided = rng.uniform(-4, 4, (700, 9))[::2, 1::2]  # non-contiguous rows and columns
    readonly = rng.uniform(-math.pi, math.pi, (CHUNK + 1, 4))
    readonly.flags.writeable = False
    return {
        "uniform (N, 4)": rng.uniform(-math.pi, math.pi, (n, 4)),
        "(a, b, 4)": rng.uniform(-10, 10, (33, 17, 4)),
        "special grid (a, b, c, d, 4)": grid,
        "large": wide,
        "tiny and subnormal": tiny,
        "strided": strided,
        "read-only": readonly,
        "one row (1, 4)": rng.uniform(-math.pi, math.pi, (1, 4)),
        "empty (0, 4)": np.zeros((0, 4)),
    }


@pytest.mark.parametrize("which", ["arm", "odd_arm"])
def test_batched_fk_is_bit_identical_to_the_frozen_kernel(
    which: str, request: pytest.FixtureRequest, rng: np.random.Generator
) -> None:
    arm: Arm = request.getfixturevalue(which)
    for name, q in _inputs(rng).items():
        T = fk(arm, q)
        assert T.shape == (*q.shape[:-1], 4, 4), name
        _same_bits(T, _old_fk(arm, q))
        if q.size:
            bottom = np.broadcast_to([0.0, 0.0, 0.0, 1.0], T[..., 3, :].shape)
            _same_bits(T[..., 3, :], np.ascontiguousarray(bottom))
            assert np.all(T[..., 2, 2].view(np.uint64) == 0), name  # +0.0, as before


def test_single_configuration_matches_the_batch(arm: Arm, rng: np.random.Generator) -> None:
    # the (4,) path uses math.sin/cos (not the half-angle tangent): agreement to round-off
    for q in [*rng.uniform(-math.pi, math.pi, (50, 4)), SPECIAL[:4], SPECIAL[4:8]]:
        np.testing.assert_allclose(fk(arm, q), fk(arm, q[None])[0], rtol=0, atol=2e-15)


def test_fk_does_not_modify_its_input(arm: Arm, rng: np.random.Generator) -> None:
    q = rng.uniform(-math.pi, math.pi, (CHUNK + 5, 4))
    before = q.copy()
    fk(arm, q)
    _same_bits(q, before)
