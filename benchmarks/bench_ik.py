"""IK benchmarks: closed form and LM against robotics-toolbox-python's C++ ik_LM and ikpy."""

from __future__ import annotations

import math

import numpy as np
from oracles import rtb_robot  # type: ignore[import-not-found]
from timing import interleaved, loop  # type: ignore[import-not-found]

import conebot


def _ikpy_chain(arm: conebot.Arm):  # type: ignore[no-untyped-def]
    """The arm as an ikpy chain (URDF-style links built from the DH placements)."""
    from ikpy.chain import Chain
    from ikpy.link import OriginLink, URDFLink
    from scipy.spatial.transform import Rotation

    def rpy(R: np.ndarray) -> np.ndarray:
        return Rotation.from_matrix(R).as_euler("xyz")

    def rz(t: float) -> np.ndarray:
        return Rotation.from_euler("z", t).as_matrix()

    rx90 = Rotation.from_euler("x", math.pi / 2).as_matrix()
    z = np.array([0.0, 0.0, 1.0])
    links = [
        OriginLink(),
        URDFLink("j1", np.zeros(3), np.zeros(3), rotation=z),
        URDFLink("j2", np.array([0, 0, arm.d1]), rpy(rx90 @ rz(math.pi / 2)), rotation=z),
        URDFLink("j3", np.array([arm.a2, 0, 0]), rpy(rz(-math.pi / 2 - arm.gamma)), rotation=z),
        URDFLink("j4", np.array([arm.a3, 0, 0]), np.zeros(3), rotation=z),
        URDFLink("tcp", np.array([arm.a4, 0, 0]), np.zeros(3), rotation=None, joint_type="fixed"),
    ]
    return Chain(links, active_links_mask=[False, True, True, True, True, False])


def bench_ik(quick: bool) -> list[dict[str, object]]:
    arm = conebot.seed_arm()
    rng = np.random.default_rng(1)
    n = 200 if quick else 1000
    q_true = conebot.wrap_angle(
        conebot.level_configuration(arm, rng.uniform(-math.pi, math.pi, (n, 3)))
    )
    T = conebot.fk(arm, q_true)
    P = T[:, :3, 3].copy()
    ets = rtb_robot(arm).ets()
    home = np.zeros(4)

    # rtb ik_LM on the full level pose, from home, to machine precision (tol is on ½‖e‖²)
    def rtb(Tk: np.ndarray):  # type: ignore[no-untyped-def]
        return ets.ik_LM(Tk, q0=home, ilimit=100, slimit=10, tol=1e-24, k=1e-8, method="sugihara")

    rtb_ok = np.mean(
        [np.linalg.norm(conebot.fk(arm, rtb(Tk).q)[:3, 3] - Tk[:3, 3]) < 1e-10 for Tk in T[:200]]
    )
    lm_ok = np.mean([conebot.ik_numeric(arm, p, home).converged for p in P])
    N = 100_000 if quick else 1_000_000
    PB = conebot.tcp_position(
        arm, conebot.level_configuration(arm, rng.uniform(-math.pi, math.pi, (N, 3)))
    )
    N2 = 10_000
    # every case in turns, so that rtb and conebot see the same load (see timing.interleaved)
    m = interleaved(
        {
            "rtb": (loop(rtb, T), n),
            "cf": (loop(lambda p: conebot.ik(arm, p), P), n),
            "lm": (loop(lambda p: conebot.ik_numeric(arm, p, home), P), n),
            "batch": (lambda: conebot.ik_batch(arm, PB, verify=False), N),
            "batch_verify": (lambda: conebot.ik_batch(arm, PB), N),
            "lm_batch": (lambda: conebot.ik_numeric_batch(arm, PB[:N2], home), N2),
        },
        repeat=3 if quick else 5,
    )
    t_rtb = m["rtb"][0]
    t_lm = m["lm"][0]

    def row(name: str, key: str, baseline: str) -> dict[str, object]:
        return {
            "name": name,
            "conebot_s": m[key][0],
            "baseline_s": t_rtb,
            "baseline": baseline,
            "spread": f"±{m[key][1] / 2:.0%} / ±{m['rtb'][1] / 2:.0%}",
        }

    rows: list[dict[str, object]] = [
        row(
            "IK closed form (all branches) per call",
            "cf",
            f"rtb ets().ik_LM from home ({rtb_ok:.0%} reach 1e-10 m)",
        ),
        row(f"IK LM per call ({lm_ok:.0%} to 1e-10 m)", "lm", "rtb ets().ik_LM from home"),
    ]
    try:
        chain = _ikpy_chain(arm)
        assert np.allclose(chain.forward_kinematics([0, *q_true[0], 0])[:3, 3], P[0], atol=1e-9)

        def ikpy_solve(k: int) -> object:
            x4 = T[k, :3, 0]
            return chain.inverse_kinematics(P[k], target_orientation=x4, orientation_mode="X")

        k_ikpy = 20 if quick else 50
        t_ikpy = interleaved({"ikpy": (loop(ikpy_solve, range(k_ikpy)), k_ikpy)}, 3)["ikpy"][0]
        rows.append(
            {
                "name": "IK LM per call (vs ikpy)",
                "conebot_s": t_lm,
                "baseline_s": t_ikpy,
                "baseline": "ikpy inverse_kinematics (scipy), position + level x-axis",
            }
        )
    except ImportError:
        pass

    rows += [
        row(f"IK closed form batched N={N:.0e}, per target", "batch", "rtb ets().ik_LM per call"),
        row(
            f"IK closed form batched N={N:.0e}, verify=True, per target",
            "batch_verify",
            "rtb ets().ik_LM per call",
        ),
        row("IK LM batched N=1e4, per target", "lm_batch", "rtb ets().ik_LM per call"),
    ]
    return rows
