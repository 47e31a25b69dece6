"""Inverse dynamics against two independent engines: pinocchio's RNEA on the exported URDF and
MuJoCo's mj_inverse on the exported MJCF, 10⁴ random states and payloads each."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from conebot import InputError
from conebot.config import load_cell
from conebot.dynamics import gravity_torque, inverse_dynamics, torque_terms
from conebot.model.arm import Arm
from conebot.model.cell import Cell
from tests.oracles import pin_from_urdf, random_dynamics_arm

TOL_NM = 1e-9
N_PAYLOADS, PER_PAYLOAD = 10, 1000  # 10⁴ states


@functools.cache
def cell(name: str) -> Cell:
    return load_cell(name)


def _arm(which: str) -> Arm:
    return random_dynamics_arm(np.random.default_rng(7)) if which == "random" else cell(which).arm


def _states(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    return rng.uniform(-3, 3, (n, 4)), rng.uniform(-3, 3, (n, 4)), rng.uniform(-20, 20, (n, 4))


def _friction(arm: Arm, qd: np.ndarray) -> np.ndarray:
    dyn = arm.dynamics
    assert dyn is not None
    b = np.array([m.viscous for m in dyn.motors])
    c = np.array([m.coulomb for m in dyn.motors])
    out: np.ndarray = b * qd + c * np.sign(qd)
    return out


@pytest.mark.parametrize("which", ["compact", "default", "random"])
def test_rnea_equals_pinocchio_on_the_exported_urdf(which: str) -> None:
    pin = pytest.importorskip("pinocchio")
    arm = _arm(which)
    rng = np.random.default_rng(1)
    worst = 0.0
    for payload in rng.uniform(0.0, 2.0, N_PAYLOADS):
        model = pin_from_urdf(arm, float(payload))
        data = model.createData()
        q, qd, qdd = _states(rng, PER_PAYLOAD)
        ours = inverse_dynamics(arm, q, qd, qdd, payload)
        ref = np.array([pin.rnea(model, data, q[k], qd[k], qdd[k]) for k in range(PER_PAYLOAD)])
        worst = max(worst, float(np.max(np.abs(ours - ref - _friction(arm, qd)))))
    assert worst <= TOL_NM


@pytest.mark.parametrize("which", ["compact", "default", "random"])
def test_rnea_equals_mujoco_inverse_on_the_exported_mjcf(which: str) -> None:
    mujoco = pytest.importorskip("mujoco")
    from dataclasses import replace

    from conebot.export.mjcf import mjcf

    arm = _arm(which)
    base = cell("compact") if which == "random" else cell(which)
    c = replace(base, arm=arm)
    model = mujoco.MjModel.from_xml_string(mjcf(c, payload_kg=1.0))
    # rigid-body dynamics only: no contacts, limits or dry friction (a soft constraint in
    # MuJoCo); conebot's Coulomb term τ_c·sign(q̇) is added to MuJoCo's answer below
    off = mujoco.mjtDisableBit
    model.opt.disableflags |= off.mjDSBL_CONTACT | off.mjDSBL_LIMIT | off.mjDSBL_FRICTIONLOSS
    data = mujoco.MjData(model)
    cone = model.body("cone").id
    dyn = arm.dynamics
    assert dyn is not None
    coulomb = np.array([m.coulomb for m in dyn.motors])
    rng = np.random.default_rng(2)
    worst = 0.0
    for payload in rng.uniform(0.0, 2.0, N_PAYLOADS):
        model.body_mass[cone] = payload
        model.body_inertia[cone] = 0.4 * payload * dyn.payload.radius**2
        q, qd, qdd = _states(rng, PER_PAYLOAD)
        ours = inverse_dynamics(arm, q, qd, qdd, payload)
        for k in range(PER_PAYLOAD):
            data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
            mujoco.mj_inverse(model, data)
            ref = data.qfrc_inverse + coulomb * np.sign(qd[k])
            worst = max(worst, float(np.max(np.abs(ours[k] - ref))))
    assert worst <= TOL_NM


def test_batch_equals_loop_and_payload_broadcasts(rng: np.random.Generator) -> None:
    arm = cell("compact").arm
    for shape in [(), (7,), (2, 3, 5)]:
        q, qd, qdd = (rng.uniform(-2, 2, (*shape, 4)) for _ in range(3))
        p = rng.uniform(0, 1, shape)
        out = inverse_dynamics(arm, q, qd, qdd, p)
        assert out.shape == (*shape, 4)
        flat = [
            inverse_dynamics(arm, a, b, c, float(m))
            for a, b, c, m in zip(
                q.reshape(-1, 4), qd.reshape(-1, 4), qdd.reshape(-1, 4), p.reshape(-1), strict=True
            )
        ]
        np.testing.assert_allclose(out.reshape(-1, 4), np.array(flat), rtol=0, atol=1e-13)


def test_terms_sum_to_the_torque_and_scale_as_documented(rng: np.random.Generator) -> None:
    arm = _arm("random")
    q, qd, qdd = _states(rng, 50)
    terms = torque_terms(arm, q, qd, qdd, 0.3)
    np.testing.assert_allclose(sum(terms), inverse_dynamics(arm, q, qd, qdd, 0.3), atol=1e-12)
    k = 1.7  # the same path k times slower: q̇/k, q̈/k²
    slow = inverse_dynamics(arm, q, qd / k, qdd / k**2, 0.3)
    np.testing.assert_allclose(
        terms.inertial / k**2 + terms.viscous / k + terms.static, slow, atol=1e-12
    )
    coulomb = _friction(arm, qd) - _friction(arm, 0 * qd) - terms.viscous
    np.testing.assert_allclose(terms.static - coulomb, gravity_torque(arm, q, 0.3), atol=1e-12)


def test_a_point_mass_on_a_horizontal_arm_by_hand() -> None:
    """Joint 2's holding torque with the arm stretched horizontally: Σ m·g·x by hand."""
    from dataclasses import replace

    from conebot.model.inertia import GRAVITY_MPS2, Dynamics, LinkInertia, Motor, Payload

    tiny = (1e-9, 1e-9, 1e-9, 0.0, 0.0, 0.0)
    links = (
        LinkInertia(1.0, (0.0, 0.0, 0.0), tiny),
        LinkInertia(2.0, (-0.1, 0.0, 0.0), tiny),
        LinkInertia(0.5, (0.0, 0.0, 0.0), tiny),
        LinkInertia(0.1, (0.0, 0.0, 0.0), tiny),
    )
    dyn = Dynamics(links, (Motor(1.0),) * 4, Payload(com=(0.0, 0.0, 0.0)))  # type: ignore[arg-type]
    arm = replace(cell("compact").arm, dynamics=dyn, gamma=0.0)
    # q2 = −90° lays link 2 along +x; with γ = 0, q3 = +90° keeps links 3 and 4 on it (a COM at
    # the origin of frame i sits at the link's far end)
    q = np.array([0.0, -np.pi / 2, np.pi / 2, 0.0])
    x = [0.3 - 0.1, 0.3 + 0.28, 0.3 + 0.28 + 0.1, 0.68]  # COMs of links 2–4, then the payload
    m = [2.0, 0.5, 0.1, 0.25]
    by_hand = GRAVITY_MPS2 * sum(mi * xi for mi, xi in zip(m, x, strict=True))
    tau = gravity_torque(arm, q, 0.25)
    assert abs(abs(tau[1]) - by_hand) < 1e-12 and abs(tau[0]) < 1e-12


def test_refuses_bad_input() -> None:
    arm = cell("compact").arm
    with pytest.raises(InputError, match=r"payload = -1\.0 is invalid"):
        inverse_dynamics(arm, np.zeros(4), np.zeros(4), np.zeros(4), -1.0)
    with pytest.raises(InputError, match=r"payload = nan is invalid"):
        inverse_dynamics(arm, np.zeros(4), np.zeros(4), np.zeros(4), float("nan"))
    with pytest.raises(InputError, match="qd must have shape"):
        inverse_dynamics(arm, np.zeros(4), np.zeros(3), np.zeros(4))
    with pytest.raises(InputError, match="must broadcast"):
        inverse_dynamics(arm, np.zeros((2, 4)), np.zeros((3, 4)), np.zeros(4))
    with pytest.raises(InputError, match=r"has no inertial model; add an \[arm\.dynamics\]"):
        inverse_dynamics(Arm(1, 1, 1, 1, 0.5), np.zeros(4), np.zeros(4), np.zeros(4))
