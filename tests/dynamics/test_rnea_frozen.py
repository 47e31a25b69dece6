"""The planar RNEA of :mod:`conebot.dynamics.rnea` against the generic base-frame RNEA it
replaced (issue 12; kept below verbatim as the reference), on seeded random states, payloads,
shapes and broadcasts, on the compact, default and random arms and a tilted gravity."""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np
import pytest
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.config import load_cell
from conebot.dynamics import gravity_torque, inverse_dynamics, rnea_numpy, torque_terms
from conebot.errors import InputError
from conebot.model.arm import Arm
from conebot.model.inertia import Dynamics
from conebot.model.kinematics import frames
from tests.oracles import random_dynamics_arm

# Frozen oracle: src/conebot/dynamics/rnea.py at d576d19, verbatim but for docstrings,
# the public names (prefixed _frozen_) and torque_terms returning a plain tuple.


def require_dynamics(arm: Arm) -> Dynamics:
    if arm.dynamics is None:
        raise InputError(
            f"arm '{arm.name}' ({arm.source}) has no inertial model; add an "
            "[arm.dynamics] table (torque_max_nm at least)"
        )
    return arm.dynamics


Vec = tuple[FloatArray, FloatArray, FloatArray]
"""A batch of 3-vectors as its three components, each (n,) (contiguous: fast elementwise)."""


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(*vs: Vec) -> Vec:
    return (sum(v[0] for v in vs), sum(v[1] for v in vs), sum(v[2] for v in vs))  # type: ignore[return-value]


def _scale(s: FloatArray | float, v: Vec) -> Vec:
    return (s * v[0], s * v[1], s * v[2])


def _rot(R: list[list[FloatArray]], v: Vec, transpose: bool = False) -> Vec:
    """R·v (or Rᵀ·v) for a batch of rotations given as 3×3 component arrays."""
    if transpose:
        return tuple(
            R[0][i] * v[0] + R[1][i] * v[1] + R[2][i] * v[2]  # type: ignore[return-value]
            for i in range(3)
        )
    return tuple(
        R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2]  # type: ignore[return-value]
        for i in range(3)
    )


def _const(M: FloatArray, v: Vec) -> Vec:
    """A constant 3×3 matrix times a batch of vectors."""
    return tuple(
        M[i, 0] * v[0] + M[i, 1] * v[1] + M[i, 2] * v[2]  # type: ignore[return-value]
        for i in range(3)
    )


def _rnea(
    dyn: Dynamics,
    F: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    payload: FloatArray,
    gravity: bool,
) -> FloatArray:
    """Rigid-body joint torques (n, 4) for frames F (n, 5, 4, 4), rates (n, 4), payload (n,)."""
    n = F.shape[0]
    comp = np.ascontiguousarray(np.moveaxis(F[:, :, :3, :], 0, -1))  # (5, 3, 4, n)
    z: list[Vec] = [(comp[i, 0, 2], comp[i, 1, 2], comp[i, 2, 2]) for i in range(4)]
    o: list[Vec] = [(comp[i, 0, 3], comp[i, 1, 3], comp[i, 2, 3]) for i in range(5)]
    Rs = [[[comp[i, r, c] for c in range(3)] for r in range(3)] for i in range(1, 5)]
    zero = np.zeros(n)
    w: Vec = (zero, zero, zero)
    dw: Vec = (zero, zero, zero)
    g = dyn.gravity if gravity else (0.0, 0.0, 0.0)
    a: Vec = (zero - g[0], zero - g[1], zero - g[2])
    qdT, qddT = np.ascontiguousarray(qd.T), np.ascontiguousarray(qdd.T)
    acc, rs, moments = [], [], []
    for i, link in enumerate(dyn.links):
        zq = _scale(qdT[i], z[i])
        dw = _add(dw, _scale(qddT[i], z[i]), _cross(w, zq))
        w = _add(w, zq)
        p = _add(o[i + 1], _scale(-1.0, o[i]))
        a = _add(a, _cross(dw, p), _cross(w, _cross(w, p)))
        com = link.com
        R = Rs[i]
        r = tuple(R[k][0] * com[0] + R[k][1] * com[1] + R[k][2] * com[2] for k in range(3))
        rs.append(r)
        acc.append(_add(a, _cross(dw, r), _cross(w, _cross(w, r))))  # type: ignore[arg-type]
        Ic = link.matrix
        Iw_dw = _rot(R, _const(Ic, _rot(R, dw, transpose=True)))
        Iw_w = _rot(R, _const(Ic, _rot(R, w, transpose=True)))
        moments.append(_add(Iw_dw, _cross(w, Iw_w)))
    # the payload: a solid sphere (isotropic inertia 2/5·m·r²) at its centre in frame 4
    pl = dyn.payload
    R4 = Rs[3]
    rp = tuple(R4[k][0] * pl.com[0] + R4[k][1] * pl.com[1] + R4[k][2] * pl.com[2] for k in range(3))
    ap = _add(a, _cross(dw, rp), _cross(w, _cross(w, rp)))  # type: ignore[arg-type]  # a: o_4's
    f = _scale(payload, ap)
    nn = _add(_scale((0.4 * pl.radius**2) * payload, dw), _cross(rp, f))  # type: ignore[arg-type]
    tau = np.empty((n, 4))
    for i in range(3, -1, -1):
        fb = _scale(dyn.links[i].mass, acc[i])
        lever = _add(o[i + 1], _scale(-1.0, o[i]))
        nn = _add(nn, _cross(lever, f), _cross(_add(lever, rs[i]), fb), moments[i])  # type: ignore[arg-type]
        f = _add(f, fb)
        tau[:, i] = z[i][0] * nn[0] + z[i][1] * nn[1] + z[i][2] * nn[2]
    return tau


def _inputs(
    arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike
) -> tuple[Dynamics, tuple[int, ...], FloatArray, FloatArray, FloatArray, FloatArray]:
    dyn = require_dynamics(arm)
    qa, qda, qdda = (check_array(x, 4, n) for x, n in ((q, "q"), (qd, "qd"), (qdd, "qdd")))
    try:
        pa = np.asarray(payload, dtype=np.float64)
        shape = np.broadcast_shapes(qa.shape[:-1], qda.shape[:-1], qdda.shape[:-1], pa.shape)
    except (TypeError, ValueError) as exc:
        raise InputError(f"q, qd, qdd (..., 4) and payload (...) must broadcast: {exc}") from None
    if not np.all((pa >= 0) & np.isfinite(pa)):
        raise InputError.invalid("payload", payload, "finite masses ≥ 0 [kg]", "argument")
    flat = [np.broadcast_to(x, (*shape, 4)).reshape(-1, 4) for x in (qa, qda, qdda)]
    return dyn, shape, flat[0], flat[1], flat[2], np.broadcast_to(pa, shape).reshape(-1)


def _frozen_torque_terms(
    arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike = 0.0
) -> tuple[FloatArray, ...]:
    dyn, shape, qf, qdf, qddf, pf = _inputs(arm, q, qd, qdd, payload)
    F = frames(arm, qf)
    zero = np.zeros_like(qdf)
    arm_j = np.array([m.armature for m in dyn.motors])
    inertial = _rnea(dyn, F, qdf, qddf, pf, gravity=False) + arm_j * qddf
    grav = _rnea(dyn, F, zero, zero, pf, gravity=True)
    visc = np.array([m.viscous for m in dyn.motors]) * qdf
    static = grav + np.array([m.coulomb for m in dyn.motors]) * np.sign(qdf)
    return tuple(x.reshape(*shape, 4) for x in (inertial, visc, static))


def _frozen_inverse_dynamics(
    arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, payload: ArrayLike = 0.0
) -> FloatArray:
    dyn, shape, qf, qdf, qddf, pf = _inputs(arm, q, qd, qdd, payload)
    F = frames(arm, qf)
    tau = _rnea(dyn, F, qdf, qddf, pf, gravity=True)
    for j, m in enumerate(dyn.motors):
        tau[:, j] += m.armature * qddf[:, j] + m.viscous * qdf[:, j]
        tau[:, j] += m.coulomb * np.sign(qdf[:, j])
    out: FloatArray = tau.reshape(*shape, 4)
    return out


def _frozen_gravity_torque(arm: Arm, q: ArrayLike, payload: ArrayLike = 0.0) -> FloatArray:
    qa = check_array(q, 4, "q")
    return _frozen_inverse_dynamics(arm, qa, np.zeros_like(qa), np.zeros_like(qa), payload)


# ---- the tests ----

REL = 1e-12
"""Agreement relative to the batch's torque scale, max |τ| (measured worst: see the note)."""
ARMS = ["compact", "default", "random1", "random2", "random3", "tilted"]


@functools.cache
def _arm(which: str) -> Arm:
    if which.startswith("random"):  # full inertias, off-axis centres, odd lengths and γ
        return random_dynamics_arm(np.random.default_rng(int(which[6:])))
    if which == "tilted":  # gravity off the base's z axis: every term of the weights' torques
        arm = load_cell("default").arm
        assert arm.dynamics is not None
        return replace(arm, dynamics=replace(arm.dynamics, gravity=(1.3, -2.1, -9.4)))
    return load_cell(which).arm


def _states(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    q = rng.uniform(-4.0, 4.0, (*shape, 4))
    qd, qdd = rng.uniform(-3.0, 3.0, (*shape, 4)), rng.uniform(-20.0, 20.0, (*shape, 4))
    return q, qd, qdd, rng.uniform(0.0, 2.0, shape)


def _worst(new: FloatArray, ref: FloatArray, scale: float) -> float:
    assert new.shape == ref.shape
    return float(np.max(np.abs(new - ref), initial=0.0)) / scale


def _compare(arm: Arm, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, p: ArrayLike) -> float:
    """The worst difference of all three functions and every term, relative to max |τ|."""
    ref = _frozen_inverse_dynamics(arm, q, qd, qdd, p)
    scale = max(float(np.max(np.abs(ref), initial=0.0)), 1e-300)
    worst = _worst(inverse_dynamics(arm, q, qd, qdd, p), ref, scale)
    terms = torque_terms(arm, q, qd, qdd, p)
    for new_term, ref_term in zip(terms, _frozen_torque_terms(arm, q, qd, qdd, p), strict=True):
        worst = max(worst, _worst(new_term, ref_term, scale))
    return max(worst, _worst(gravity_torque(arm, q, p), _frozen_gravity_torque(arm, q, p), scale))


@pytest.mark.parametrize("which", ARMS)
def test_equals_the_frozen_rnea_on_random_states(which: str) -> None:
    arm = _arm(which)
    q, qd, qdd, p = _states(np.random.default_rng(ARMS.index(which)), (3000,))
    qd[:200, 1:] = 0.0  # joint 1 still, then everything at rest: sign(0) and the pure weights
    qd[100:200] = qdd[100:200] = 0.0
    p[:50] = 0.0
    assert _compare(arm, q, qd, qdd, p) <= REL


@pytest.mark.parametrize(
    ("sq", "sqd", "sqdd", "sp"),
    [
        ((), (), (), ()),
        ((7,), (7,), (7,), ()),
        ((2, 3, 5),) * 4,
        ((5,), (), (1,), (5,)),
        ((3, 1), (1, 4), (), (3, 4)),
        ((), (6,), (), (2, 1)),
        ((0,), (0,), (0,), ()),
    ],
)
def test_equals_the_frozen_rnea_on_every_shape_and_broadcast(
    sq: tuple[int, ...], sqd: tuple[int, ...], sqdd: tuple[int, ...], sp: tuple[int, ...]
) -> None:
    rng = np.random.default_rng(len(sq) + 10 * len(sqd) + 100 * len(sp))
    q, qd, qdd = _states(rng, sq)[0], _states(rng, sqd)[1], _states(rng, sqdd)[2]
    p = _states(rng, sp)[3]
    for which in ("compact", "random1"):
        arm = _arm(which)
        assert _compare(arm, q, qd, qdd, p) <= REL
        assert _compare(arm, q, qd, qdd, 0.4) <= REL  # a plain float payload
    shape = np.broadcast_shapes(sq, sqd, sqdd, sp)
    assert inverse_dynamics(_arm("compact"), q, qd, qdd, p).shape == (*shape, 4)


def test_chunks_join_seamlessly(monkeypatch: pytest.MonkeyPatch) -> None:
    """A batch across several chunks: the default size, then chunks of 7 against one chunk."""
    arm = _arm("random2")
    q, qd, qdd, p = _states(np.random.default_rng(5), (2 * rnea_numpy.CHUNK + 5,))
    assert _compare(arm, q, qd, qdd, p) <= REL
    whole = torque_terms(arm, q[:60], qd[:60], qdd[:60], p[:60])
    monkeypatch.setattr(rnea_numpy, "CHUNK", 7)
    pieces = torque_terms(arm, q[:60], qd[:60], qdd[:60], p[:60])
    for a, b in zip(pieces, whole, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)


Z = np.zeros(4)


@pytest.mark.parametrize(
    "args",
    [
        (Z, Z, Z, -1.0),
        (Z, Z, Z, np.nan),
        (Z, np.zeros(3), Z, 0.0),
        (Z, Z, Z, [0.1, -0.2]),
        (np.zeros((2, 4)), np.zeros((3, 4)), Z, 0.0),
        ([[0, 0, 0, np.inf]], Z, Z, 0.0),
        ("a", Z, Z, 0.0),
        (np.zeros((2, 4)), Z, Z, [0.1, 0.2, 0.3]),
        (Z, Z, [1e7, 0, 0, 0], 0.0),
    ],
)
def test_refuses_what_the_frozen_rnea_refused(args: tuple[object, ...]) -> None:
    arm = _arm("compact")
    pairs = ((inverse_dynamics, _frozen_inverse_dynamics), (torque_terms, _frozen_torque_terms))
    for new, old in pairs:
        with pytest.raises(InputError) as ref:
            old(arm, *args)  # type: ignore[operator]
        with pytest.raises(InputError, match=f"^{_escape(str(ref.value))}$"):
            new(arm, *args)  # type: ignore[operator]
    bare = Arm(1, 1, 1, 1, 0.5)
    with pytest.raises(InputError) as ref:
        _frozen_gravity_torque(bare, np.zeros(4))
    with pytest.raises(InputError, match=f"^{_escape(str(ref.value))}$"):
        gravity_torque(bare, np.zeros(4))


def _escape(text: str) -> str:
    import re

    return re.escape(text)


def test_a_model_built_with_arrays_is_not_refused() -> None:
    """Dynamics fields given as arrays (unhashable, so not cached) give the same torques."""
    from conebot.model.inertia import LinkInertia

    arm = _arm("random3")
    dyn = arm.dynamics
    assert dyn is not None
    links = tuple(LinkInertia(lk.mass, np.array(lk.com), lk.inertia) for lk in dyn.links)
    loose = replace(arm, dynamics=replace(dyn, links=links))  # type: ignore[arg-type]
    q, qd, qdd, p = _states(np.random.default_rng(9), (40,))
    assert _compare(loose, q, qd, qdd, p) <= REL
    np.testing.assert_array_equal(
        inverse_dynamics(loose, q, qd, qdd, p), inverse_dynamics(arm, q, qd, qdd, p)
    )
