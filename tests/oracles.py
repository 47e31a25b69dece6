"""Independent implementations used only as test oracles (robotics-toolbox-python, pinocchio,
coal)."""

from __future__ import annotations

import math

import numpy as np

from conebot.model.arm import Arm


def rtb_robot(arm: Arm):  # type: ignore[no-untyped-def]
    """The arm as a robotics-toolbox-python DHRobot (standard DH)."""
    import roboticstoolbox as rtb

    return rtb.DHRobot(
        [
            rtb.RevoluteDH(d=arm.d1, a=0.0, alpha=math.pi / 2),
            rtb.RevoluteDH(a=arm.a2, offset=math.pi / 2),
            rtb.RevoluteDH(a=arm.a3, offset=-math.pi / 2 - arm.gamma),
            rtb.RevoluteDH(a=arm.a4),
        ],
        name="conebot",
    )


def pin_model(arm: Arm):  # type: ignore[no-untyped-def]
    """The arm as a pinocchio model: four revolute-Z joints and a TCP frame.

    Joint i rotates about z_{i-1}; its placement in the parent joint frame is
    Tz(d_{i-1})·Tx(a_{i-1})·Rx(α_{i-1})·Rz(offset_i). The TCP frame sits at
    Tz(d4)·Tx(a4)·Rx(α4) in joint 4.
    """
    import pinocchio as pin

    rows = [  # (a, alpha, d, offset)
        (0.0, math.pi / 2, arm.d1, 0.0),
        (arm.a2, 0.0, 0.0, math.pi / 2),
        (arm.a3, 0.0, 0.0, -math.pi / 2 - arm.gamma),
        (arm.a4, 0.0, 0.0, 0.0),
    ]

    def after(a: float, alpha: float, d: float) -> np.ndarray:
        M = np.eye(4)
        M[2, 3] = d
        Tx = np.eye(4)
        Tx[0, 3] = a
        Rx = np.eye(4)
        Rx[1:3, 1:3] = [[math.cos(alpha), -math.sin(alpha)], [math.sin(alpha), math.cos(alpha)]]
        return M @ Tx @ Rx

    def rz(t: float) -> np.ndarray:
        M = np.eye(4)
        M[:2, :2] = [[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]]
        return M

    model = pin.Model()
    parent = 0
    prev = np.eye(4)
    for i, (a, alpha, d, off) in enumerate(rows):
        placement = pin.SE3(prev @ rz(off))
        parent = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
        prev = after(a, alpha, d)
    model.addFrame(pin.Frame("tcp", parent, 0, pin.SE3(prev), pin.FrameType.OP_FRAME))
    return model


def coal_distance(g1, T1, g2, T2) -> float:  # type: ignore[no-untyped-def]
    """Signed distance between two coal geometries at two transforms [m]."""
    import coal  # the caller has skipped when coal is missing

    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    return float(coal.distance(g1, T1, g2, T2, req, coal.DistanceResult()))


def coal_capsule(a: np.ndarray, b: np.ndarray, r: float):  # type: ignore[no-untyped-def]
    """A coal capsule (axis along z) and its transform for the segment ab of radius r."""
    import coal  # the caller has skipped when coal is missing

    z = b - a
    L = float(np.linalg.norm(z))
    z = z / L
    x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    T = coal.Transform3s()
    T.setRotation(np.column_stack([x, np.cross(z, x), z]))
    T.setTranslation((a + b) / 2)
    return coal.Capsule(r, L), T


def coal_at(p: np.ndarray, R: np.ndarray | None = None):  # type: ignore[no-untyped-def]
    """A coal transform at p (rotation R)."""
    import coal  # the caller has skipped when coal is missing

    T = coal.Transform3s()
    T.setTranslation(p)
    if R is not None:
        T.setRotation(R)
    return T


def random_dynamics_arm(rng: np.random.Generator) -> Arm:
    """An arm with random lengths, full (off-diagonal) inertias, off-axis centres, motors with
    rotor inertia and friction, and an off-centre payload: catches frame mix-ups that capsule
    defaults (diagonal, on-axis) would hide."""
    from scipy.spatial.transform import Rotation

    from conebot.model.inertia import Dynamics, LinkInertia, Motor, Payload

    links = []
    for i in range(4):
        R = Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
        moments = rng.uniform(1.0, 2.0, 3) * 1e-2  # any ≤ 2 ≤ sum of two: realisable
        Ic = R @ np.diag(moments) @ R.T
        links.append(
            LinkInertia(
                float(rng.uniform(0.2, 3.0)),
                tuple(rng.uniform(-0.2, 0.2, 3)),
                (Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2]),
                f"link {i + 1}",
            )
        )
    motors = tuple(
        Motor(
            50.0,
            float(rng.uniform(1, 100)),
            float(rng.uniform(0, 1e-4)),
            float(rng.uniform(0, 1)),
            float(rng.uniform(0, 1)),
        )
        for _ in range(4)
    )
    payload = Payload(0.05, 0.1, (), tuple(rng.uniform(-0.1, 0.1, 3)), 0.04)
    lengths = rng.uniform(0.1, 1.0, 4)
    return Arm(
        d1=float(lengths[0]),
        a2=float(lengths[1]),
        a3=float(lengths[2]),
        a4=float(lengths[3]),
        gamma=float(rng.uniform(-1, 1)),
        name="random",
        dynamics=Dynamics(tuple(links), motors, payload),
    )  # type: ignore[arg-type]


def pin_from_urdf(arm: Arm, payload_kg: float):  # type: ignore[no-untyped-def]
    """pinocchio's model of conebot's exported URDF, with conebot's gravity and the rotors'
    reflected inertia (URDF has no field for it; pinocchio's RNEA adds ``model.armature``)."""
    import pinocchio as pin

    from conebot.export import urdf

    model = pin.buildModelFromXML(urdf(arm, payload_kg=payload_kg))
    dyn = arm.dynamics
    assert dyn is not None
    model.gravity.linear = np.asarray(dyn.gravity)
    model.armature = np.array([m.armature for m in dyn.motors])
    return model


def law_speed_bracket(profile, samples: int = 65) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """[lo, hi] ∋ sup |ṡ| of a piecewise-constant-jerk law, from samples alone: ``samples``
    evenly spaced instants on each piece (through ``evaluate``, not ``peak_speed``); between
    two samples h apart ṡ is one parabola with |s⃛| = |j|, so it rises at most |j|·h²/8 above
    the larger of them."""
    from conebot.trajectory.profile import evaluate

    T, J = np.asarray(profile.t), np.abs(np.asarray(profile.j))
    dt = np.diff(T)
    u = np.linspace(0.0, 1.0, samples)
    t = T[:-1, None] + dt[:, None] * u[None, :]  # (K, samples), both ends of every piece
    v = np.abs(evaluate(profile, t)[1])
    v[:, -1] = np.abs(evaluate(profile, T[1:], side="left")[1])  # the piece's own end
    h = dt / (samples - 1)
    return float(v.max()), float(np.max(v.max(axis=1) + J * h * h / 8))
