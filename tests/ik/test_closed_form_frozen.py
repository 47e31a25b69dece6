"""The single-target closed form equals, field for field and bit for bit, the one before
issue 12's per-call work (kept here as the reference), on seeded targets and every edge case."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
import pytest

from conebot import Arm, IkSolution, seed_arm, tcp_position
from conebot._validate import MAX_MAGNITUDE, check_array
from conebot.errors import InputError, UnreachableError
from conebot.ik import closed_form as cf
from conebot.model.planar import TWO_PI, wrap_angle
from tests.helpers import random_level


# Frozen oracle: src/conebot/ik/closed_form.py at ff56186, verbatim but for the prefix cf.
def _rewrap(x: float) -> float:
    w = x - TWO_PI * round(x / TWO_PI)
    return w + TWO_PI if w <= -math.pi else w


def _frozen_ik(arm, p, *, q_ref=None):  # type: ignore[no-untyped-def]
    """conebot.ik.closed_form.ik at ff56186, verbatim but for the module prefix ``cf.``."""
    t0 = time.perf_counter()
    if type(p) is np.ndarray and p.shape == (3,) and p.dtype == np.float64:
        pa = p  # the common call: skip the conversion, keep the range check below
    else:
        pa = check_array(p, 3, "p")
        if pa.ndim != 1:
            raise InputError(f"p must have shape (3,), got {pa.shape}; use ik_batch for batches")
    x, y, z = pa.tolist()
    if not (
        -MAX_MAGNITUDE <= x <= MAX_MAGNITUDE
        and -MAX_MAGNITUDE <= y <= MAX_MAGNITUDE
        and -MAX_MAGNITUDE <= z <= MAX_MAGNITUDE
    ):
        check_array(pa, 3, "p")  # raises, naming the bad value
    ref = None
    if q_ref is not None:
        ref = check_array(q_ref, 4, "q_ref")
        if ref.ndim != 1:
            raise InputError(f"q_ref must have shape (4,), got {ref.shape}")
    R = math.hypot(x, y)
    note = ""
    if R <= cf.BASE_AXIS_TOL_M:
        q1 = float(ref[0]) if ref is not None else 0.0
        note = f"on the base axis: q1 is undefined, taken as {q1:.6g} rad from " + (
            "q_ref" if ref is not None else "the default 0"
        )
    else:
        q1 = math.atan2(y, x)
    # Plain floats throughout (a numpy call costs more than this whole arithmetic); angles
    # already in (−π, π] skip wrap_angle's call (it would return them unchanged).
    d1, a2, a3, a4, g = arm.d1, arm.a2, arm.a3, arm.a4, arm.gamma
    v = z - d1
    (lo1, lo2, lo3, lo4), (hi1, hi2, hi3, hi4) = arm.limits.position_min, arm.limits.position_max
    sin, cos, atan2, sqrt, pi, wrap = math.sin, math.cos, math.atan2, math.sqrt, math.pi, _rewrap
    flat: list[float] = []
    rows: list[tuple[str, bool, float, float]] = []
    hi, lo = a2 + a3, abs(a2 - a3)
    for k in (0, 1):
        base, rho = (q1, R) if k == 0 else (q1 + pi, -R)  # front, back
        u = rho - a4
        # the elbow magnitude |e| ≥ 0 for the wrist distance D (or out of reach)
        D = math.hypot(u, v)
        outer, inner = (hi - D) * (hi + D), (D - lo) * (D + lo)
        if outer < 0.0:
            if D - hi > cf.REACH_TOL_M:
                continue
            outer = 0.0
        if inner < 0.0:
            if lo - D > cf.REACH_TOL_M:
                continue
            inner = 0.0
        if outer == 0.0 and inner == 0.0:  # a2 = a3 and D = 0: wrist on joint 2
            emag = pi
        else:
            emag = 2.0 * atan2(sqrt(outer), sqrt(inner))
        at = atan2(v, u)
        b1 = base if -pi < base <= pi else wrap(base)
        c1, s1 = cos(b1), sin(b1)  # FK of the reported q1, shared by both elbows
        in1 = lo1 <= b1 <= hi1
        beta = atan2(a3 * sin(emag), a2 + a3 * cos(emag))  # for e = −|e| it is −beta
        for j in (0, 1):  # elbow up, down
            # e < 0 puts the elbow above the shoulder-wrist line when the wrist is in front
            # of joint 2 (u ≥ 0); behind it the sign flips.
            e, sb = (-emag, -beta) if (j == 0) == (u >= 0) else (emag, beta)
            q2 = at - sb - cf.HALF_PI
            q3 = e + cf.HALF_PI + g
            q4 = g - q2 - q3  # level_q4
            b2 = q2 if -pi < q2 <= pi else wrap(q2)
            b3 = q3 if -pi < q3 <= pi else wrap(q3)
            b4 = q4 if -pi < q4 <= pi else wrap(q4)
            # FK-verify the wrapped q: the planar kernel (cos_sin_scalar, tail_sums, pitch)
            p3 = b2 + b3 - g
            p4 = p3 + b4
            r4, h4 = a4 * cos(p4), a4 * sin(p4)
            rr = a2 * -sin(b2) + (a3 * cos(p3) + r4)
            hh = a2 * cos(b2) + (a3 * sin(p3) + h4)
            ex, ey, ez = c1 * rr - x, s1 * rr - y, d1 + hh - z
            pt = b2 + b3 + b4 - g
            flat += (b1, b2, b3, b4)
            rows.append(
                (
                    cf.BRANCHES[2 * k + j],
                    in1 and lo2 <= b2 <= hi2 and lo3 <= b3 <= hi3 and lo4 <= b4 <= hi4,
                    sqrt(ex * ex + ey * ey + ez * ez),
                    abs(pt if -pi < pt <= pi else wrap(pt)),
                )
            )
    if not rows:
        raise UnreachableError(
            (x, y, z),
            float(cf.workspace_excess(arm, pa)),
            arm.name,
            (abs(arm.a2 - arm.a3), arm.a2 + arm.a3),
        )
    Q = np.array(flat).reshape(-1, 4)
    Q.flags.writeable = False  # its rows are the solutions' q (read-only views)
    dt = time.perf_counter() - t0
    tol = cf.CLOSED_FORM_TOL_M
    new = tuple.__new__
    sols = []
    for qi, (name, inside, perr, pp) in zip(Q, rows, strict=True):
        conv = perr <= tol and pp <= tol
        msg = note or (
            "" if conv else f"did not converge: residual {perr:.3g} m, pitch {pp:.3g} rad"
        )
        sols.append(new(IkSolution, (qi, name, inside, perr, pp, conv, 0, dt, msg)))
    if ref is not None:
        r1, r2, r3, r4 = ref.tolist()

        def distance(s: IkSolution) -> float:
            k1, k2, k3, k4 = s.q.tolist()
            w1, w2 = wrap_angle(k1 - r1), wrap_angle(k2 - r2)
            w3, w4 = wrap_angle(k3 - r3), wrap_angle(k4 - r4)
            return math.sqrt(w1 * w1 + w2 * w2 + w3 * w3 + w4 * w4)

        sols.sort(key=distance)
    return tuple(sols)


def _fields(sols: tuple[IkSolution, ...]) -> list[dict[str, Any]]:
    """Everything a solution reports except its wall time, floats by their bits."""
    return [
        {
            "q": s.q.tobytes(),
            "shape": s.q.shape,
            "dtype": s.q.dtype,
            "type": type(s.q),
            "flags": (s.q.flags.writeable, s.q.flags.c_contiguous, s.q.flags.aligned),
            "branch": s.branch,
            "within_limits": s.within_limits,
            "position_error_m": s.position_error_m.hex(),
            "pitch_error_rad": s.pitch_error_rad.hex(),
            "converged": s.converged,
            "iterations": s.iterations,
            "note": s.note,
            "time_s": type(s.time_s),
        }
        for s in sols
    ]


def _outcome(f: Any, arm: Arm, p: Any, **kw: Any) -> object:
    try:
        return _fields(f(arm, p, **kw))
    except (InputError, UnreachableError) as exc:
        return type(exc).__name__, str(exc)


def _targets(arm: Arm, rng: np.random.Generator) -> list[np.ndarray]:
    """Reachable, random (many unreachable or one-sided), base-axis and boundary targets."""
    P = [*tcp_position(arm, random_level(arm, rng, 1500)), *rng.uniform(-2.5, 2.5, (1500, 3))]
    P += [np.array([0.0, 0.0, z]) for z in np.linspace(-1.0, 3.0, 21)]
    P += [np.array([3e-13, -2e-13, 1.3]), np.array([arm.a4, 0.0, arm.d1])]  # axis; wrist on j2
    lo, hi = abs(arm.a2 - arm.a3), arm.a2 + arm.a3
    for D in (hi, lo, hi + 5e-13, hi + 3e-12, lo - 5e-13, lo - 3e-12):  # on, at the tolerance
        for t, c in rng.uniform(-math.pi, math.pi, (60, 2)):
            r = arm.a4 + D * math.cos(t)
            P.append(np.array([r * math.cos(c), r * math.sin(c), arm.d1 + D * math.sin(t)]))
    return P


ARMS = {
    "seed": seed_arm(),
    "odd": Arm(d1=0.4, a2=0.7, a3=0.45, a4=0.2, gamma=0.3, name="odd"),
    "equal-links": Arm(d1=0.3, a2=0.5, a3=0.5, a4=0.15, gamma=0.0, name="equal"),
}


@pytest.mark.parametrize("name", list(ARMS))
def test_ik_is_the_former_closed_form_bit_for_bit(name: str, rng: np.random.Generator) -> None:
    arm = ARMS[name]
    seen = {"4 solutions": 0, "2 solutions": 0, "unreachable": 0, "base axis": 0}
    for p in _targets(arm, rng):
        for kw in ({}, {"q_ref": rng.uniform(-4.0, 4.0, 4)}):
            old, new = _outcome(_frozen_ik, arm, p, **kw), _outcome(cf.ik, arm, p, **kw)
            assert new == old, (p.tolist(), kw)
            if isinstance(old, tuple):
                seen["unreachable"] += 1
            else:
                seen[f"{len(old)} solutions"] += 1
                seen["base axis"] += "base axis" in old[0]["note"]
    assert min(seen.values()) >= 10, seen  # every path was taken


def test_unconverged_notes_are_the_former_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(cf, "CLOSED_FORM_TOL_M", 0.0)  # any rounding error now fails the check
    arm, rng = ARMS["odd"], np.random.default_rng(3)
    unmet = 0
    for p in tcp_position(arm, random_level(arm, rng, 200)):
        old, new = _fields(_frozen_ik(arm, p)), _fields(cf.ik(arm, p))
        assert new == old
        unmet += sum(not row["converged"] and "did not converge" in row["note"] for row in new)
    assert unmet > 100


@pytest.mark.parametrize(
    "p",
    [
        [0.5, 0.2, 1.3],
        (0, 0, 1),
        np.array([0.5, 0.2, 1.3], np.float32),
        np.arange(6.0)[::2],
        np.array([[0.5, 0.2, 1.3]]),
        [0, 0, float("nan")],
        [float("inf"), 0, 0],
        [2e6, 0, 0],
        np.array([0.0, -MAX_MAGNITUDE * 1.5, 1.0]),
        [1, 2],
        "xyz",
        [[1, 2, 3], [1, 2, 3]],
        5.0,
    ],
)
def test_inputs_and_errors_are_the_former_ones(p: object) -> None:
    arm = ARMS["seed"]
    assert _outcome(cf.ik, arm, p) == _outcome(_frozen_ik, arm, p)
    for q_ref in (
        [0.1, 0.2, 0.3, 0.4],
        [1, 2, 3],
        [float("nan")] * 4,
        np.zeros((2, 4)),
        "abcd",
        [1e7, 0, 0, 0],
        np.array([9.0, -9.0, 4.0, 0.5]),
        np.array([0, 0, np.nan, 0]),
        np.array([0.0, 0.0, 0.0, -2e6]),
        np.zeros(4, np.float32),
        np.zeros((1, 4)),
        np.arange(8.0)[::2],
    ):
        assert _outcome(cf.ik, arm, p, q_ref=q_ref) == _outcome(_frozen_ik, arm, p, q_ref=q_ref)
