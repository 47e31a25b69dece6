"""The compiled RNEA (:mod:`conebot.dynamics.rnea_kernel`) against the batched numpy path it
replaces in ``inverse_dynamics`` (to ``KERNEL_REL``: the numpy path's ``tan`` and 3×3 products round
differently) and against pinocchio one state at a time, and its dispatch rule."""

from __future__ import annotations

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.dynamics import inverse_dynamics, rnea
from conebot.dynamics.rnea_kernel import KERNEL_REL, use_kernel
from conebot.model.arm import Arm
from tests.oracles import pin_from_urdf, random_dynamics_arm

ARMS = ("compact", "default", "random")


def _arm(which: str) -> Arm:
    if which == "random":
        return random_dynamics_arm(np.random.default_rng(7))
    return load_cell(which).arm


def _states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    q, qd = rng.uniform(-3, 3, (n, 4)), rng.uniform(-3, 3, (n, 4))
    qdd = rng.uniform(-20, 20, (n, 4))
    qd[: n // 4, rng.integers(0, 4)] = 0.0  # sign(0): no Coulomb term
    qd[n // 4 : n // 3] = qdd[n // 4 : n // 3] = 0.0  # at rest: the weights alone
    return q, qd, qdd, rng.uniform(0.0, 2.0, n)


def test_the_rule() -> None:
    assert [use_kernel(n) for n in (0, 1, 10**6)] == [False, True, True]


@pytest.mark.parametrize("which", ARMS)
def test_the_kernel_equals_the_numpy_path(which: str, monkeypatch: pytest.MonkeyPatch) -> None:
    arm = _arm(which)
    q, qd, qdd, p = _states(np.random.default_rng(ARMS.index(which)), 600)
    fast = np.array(
        [inverse_dynamics(arm, *x, float(m)) for *x, m in zip(q, qd, qdd, p, strict=True)]
    )
    small = np.concatenate(
        [
            inverse_dynamics(arm, q[i : i + 7], qd[i : i + 7], qdd[i : i + 7], p[i : i + 7])
            for i in range(0, 600, 7)
        ]
    )
    whole = inverse_dynamics(arm, q, qd, qdd, p)
    monkeypatch.setattr(rnea, "use_kernel", lambda n: False)
    ref = inverse_dynamics(arm, q, qd, qdd, p)
    scale = float(np.max(np.abs(ref)))
    assert np.max(np.abs(fast - ref)) <= KERNEL_REL * scale
    assert np.max(np.abs(small - ref)) <= KERNEL_REL * scale
    assert np.max(np.abs(whole - ref)) <= KERNEL_REL * scale


@pytest.mark.parametrize("which", ARMS)
def test_one_state_equals_pinocchio(which: str) -> None:
    pin = pytest.importorskip("pinocchio")
    arm = _arm(which)
    dyn = arm.dynamics
    assert dyn is not None
    b, c = (np.array([getattr(m, f) for m in dyn.motors]) for f in ("viscous", "coulomb"))
    rng = np.random.default_rng(11)
    for payload in (0.0, 0.7, 1.9):
        model = pin_from_urdf(arm, payload)
        data = model.createData()
        q, qd, qdd, _ = _states(rng, 100)
        for k in range(100):
            ref = pin.rnea(model, data, q[k], qd[k], qdd[k]) + b * qd[k] + c * np.sign(qd[k])
            ours = inverse_dynamics(arm, q[k], qd[k], qdd[k], payload)
            np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9)


def test_inputs_of_every_form_give_the_same_torques() -> None:
    """Lists, integers, read-only and strided arrays, a NumPy payload, shape (1, 4)."""
    arm = _arm("compact")
    q, qd, qdd, p = _states(np.random.default_rng(3), 4)
    ref = inverse_dynamics(arm, q[0], qd[0], qdd[0], float(p[0]))
    ro = q[0].copy()
    ro.flags.writeable = False
    wide = np.zeros((4, 2))
    wide[:, 0] = qd[0]
    for args in (
        (list(q[0]), list(qd[0]), list(qdd[0]), float(p[0])),
        (ro, wide[:, 0], qdd[0], np.float64(p[0])),
        (q[0], qd[0], qdd[0], np.array(p[0])),
    ):
        np.testing.assert_array_equal(inverse_dynamics(arm, *args), ref)
    two = inverse_dynamics(arm, q[:1], qd[:1], qdd[:1], p[:1])
    assert two.shape == (1, 4)
    np.testing.assert_array_equal(two[0], ref)
    np.testing.assert_array_equal(
        inverse_dynamics(arm, [0, 0, 0, 0], [0] * 4, [0] * 4, 1),
        inverse_dynamics(arm, np.zeros(4), np.zeros(4), np.zeros(4), 1.0),
    )


def test_arms_taken_in_turns_each_get_their_own_constants(monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel keeps the last arm's constants by identity: alternating arms (and an equal
    copy of one) never reuse another's."""
    from dataclasses import replace

    arms = [_arm("compact"), _arm("random"), _arm("default")]
    arms.append(replace(arms[1], a2=arms[1].a2 * 1.5))  # same inertial model, longer link
    q, qd, qdd, p = _states(np.random.default_rng(21), 40)
    fast = [inverse_dynamics(arms[i % 4], q[i], qd[i], qdd[i], float(p[i])) for i in range(40)]
    monkeypatch.setattr(rnea, "use_kernel", lambda n: False)
    for i in range(40):
        ref = inverse_dynamics(arms[i % 4], q[i], qd[i], qdd[i], float(p[i]))
        assert np.max(np.abs(fast[i] - ref)) <= KERNEL_REL * float(np.max(np.abs(ref)))
