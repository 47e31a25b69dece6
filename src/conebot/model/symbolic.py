"""Symbolic derivation of the arm's T04 and 6×4 Jacobian with sympy.

Symbols: joint angles q1..q4, geometry d1, a2, a3, a4, γ. The derivation multiplies the
standard DH matrices of :mod:`conebot.model.arm`'s table and forms the geometric Jacobian column
by column, exactly as the numeric code does, then simplifies entry by entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import sympy as sp
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.model.arm import Arm

Q = sp.symbols("q1:5", real=True)
D1, A2, A3, A4 = sp.symbols("d1 a2 a3 a4", positive=True)
GAMMA = sp.Symbol("gamma", real=True)


def _dh(theta: Any, d: Any, a: Any, alpha: Any) -> sp.Matrix:
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def _simplify(m: sp.Matrix) -> sp.Matrix:
    """Collapse angle sums (sin a cos b + cos a sin b → sin(a + b)) entry by entry."""
    return m.applyfunc(lambda e: sp.factor_terms(sp.trigsimp(e, method="fu")))


@dataclass(frozen=True)
class SymbolicKinematics:
    """Simplified symbolic T04 (4×4) and J (6×4) with their free symbols."""

    T04: sp.Matrix
    J: sp.Matrix
    frames: tuple[sp.Matrix, ...]

    def latex(self, which: str = "T04") -> str:
        """LaTeX of ``T04`` or ``J``."""
        return str(sp.latex(self.T04 if which == "T04" else self.J))

    def text(self, which: str = "T04") -> str:
        """Plain-text, entry-by-entry listing of ``T04`` or ``J``."""
        m = self.T04 if which == "T04" else self.J
        lines = []
        for i in range(m.rows):
            for j in range(m.cols):
                lines.append(f"{which}[{i + 1},{j + 1}] = {sp.sstr(m[i, j])}")
        return "\n".join(lines)


@lru_cache(maxsize=1)
def derive() -> SymbolicKinematics:
    """Derive and simplify T04 and the geometric Jacobian (cached; a few seconds once).

    Example:
        >>> sk = derive()
        >>> sk.J.shape
        (6, 4)
    """
    q1, q2, q3, q4 = Q
    A = [
        _dh(q1, D1, 0, sp.pi / 2),
        _dh(q2 + sp.pi / 2, 0, A2, 0),
        _dh(q3 - sp.pi / 2 - GAMMA, 0, A3, 0),
        _dh(q4, 0, A4, 0),
    ]
    # Links 2-4 share parallel axes: simplify the planar partial products first (angle sums
    # collapse), then premultiply by A1, whose entries need no simplification.
    planar = [sp.eye(4)]
    for Ai in A[1:]:
        planar.append(_simplify(planar[-1] * Ai))
    Ts = [sp.eye(4)] + [A[0] * P for P in planar]
    on = Ts[-1][:3, 3]
    cols = []
    for i in range(4):
        z = Ts[i][:3, 2]
        o = Ts[i][:3, 3]
        cols.append(sp.Matrix.vstack(z.cross(on - o), z))
    # Every entry is already c1·(planar) or s1·(planar); pulling the common factor out is enough.
    pythagoras = sp.sin(q1) ** 2 + sp.cos(q1) ** 2
    J = sp.Matrix.hstack(*cols).applyfunc(lambda e: sp.factor_terms(e).subs(pythagoras, 1))
    return SymbolicKinematics(T04=Ts[-1], J=J, frames=tuple(Ts))


def _lambdified(which: str) -> Callable[..., Any]:
    sk = derive()
    expr = sk.T04 if which == "T04" else sk.J
    return sp.lambdify((Q, D1, A2, A3, A4, GAMMA), expr, modules="numpy")  # type: ignore[no-any-return]


@lru_cache(maxsize=2)
def _cached(which: str) -> Callable[..., Any]:
    return _lambdified(which)


def _evaluate(which: str, arm: Arm, q: ArrayLike) -> FloatArray:
    qa = check_array(q, 4, "q")
    f = _cached(which)
    flat = qa.reshape(-1, 4)
    out = np.stack(
        [
            np.asarray(f(tuple(row), arm.d1, arm.a2, arm.a3, arm.a4, arm.gamma), float)
            for row in flat
        ]
    )
    return out.reshape(*qa.shape[:-1], *out.shape[-2:])


def fk_symbolic(arm: Arm, q: ArrayLike) -> FloatArray:
    """T04 from the lambdified symbolic expression, shape (..., 4, 4). Slow; for checks."""
    return _evaluate("T04", arm, q)


def jacobian_symbolic(arm: Arm, q: ArrayLike) -> FloatArray:
    """J from the lambdified symbolic expression, shape (..., 6, 4). Slow; for checks."""
    return _evaluate("J", arm, q)
