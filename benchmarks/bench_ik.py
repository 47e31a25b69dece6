"""IK benchmarks: closed form and LM against robotics-toolbox-python's C++ ik_LM and ikpy."""

from __future__ import annotations

import math
import time

import numpy as np
from oracles import rtb_robot  # type: ignore[import-not-found]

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

    def per_call(f, items) -> float:  # type: ignore[no-untyped-def]
        best = math.inf
        for _ in range(3):
            t0 = time.perf_counter()
            for it in items:
                f(it)
            best = min(best, (time.perf_counter() - t0) / len(items))
        return best

    # rtb ik_LM on the full level pose, from home, to machine precision (tol is on ½‖e‖²)
    def rtb(Tk: np.ndarray):  # type: ignore[no-untyped-def]
        return ets.ik_LM(Tk, q0=home, ilimit=100, slimit=10, tol=1e-24, k=1e-8, method="sugihara")

    t_rtb = per_call(rtb, T)
    rtb_ok = np.mean([
        np.linalg.norm(conebot.fk(arm, rtb(Tk).q)[:3, 3] - Tk[:3, 3]) < 1e-10 for Tk in T[:200]
    ])  # fmt: skip
    t_cf = per_call(lambda p: conebot.ik(arm, p), P)
    t_lm = per_call(lambda p: conebot.ik_numeric(arm, p, home), P)
    lm_ok = np.mean([conebot.ik_numeric(arm, p, home).converged for p in P])
    rows: list[dict[str, object]] = [
        {
            "name": "IK closed form (all branches) per call",
            "conebot_s": t_cf,
            "baseline_s": t_rtb,
            "baseline": f"rtb ets().ik_LM from home ({rtb_ok:.0%} reach 1e-10 m)",
        },
        {
            "name": f"IK LM per call ({lm_ok:.0%} to 1e-10 m)",
            "conebot_s": t_lm,
            "baseline_s": t_rtb,
            "baseline": "rtb ets().ik_LM from home",
        },
    ]
    try:
        chain = _ikpy_chain(arm)
        assert np.allclose(chain.forward_kinematics([0, *q_true[0], 0])[:3, 3], P[0], atol=1e-9)

        def ikpy_solve(k: int) -> object:
            x4 = T[k, :3, 0]
            return chain.inverse_kinematics(P[k], target_orientation=x4, orientation_mode="X")

        m = 20 if quick else 50
        t_ikpy = per_call(ikpy_solve, range(m))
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

    N = 100_000 if quick else 1_000_000
    PB = conebot.tcp_position(
        arm, conebot.level_configuration(arm, rng.uniform(-math.pi, math.pi, (N, 3)))
    )
    t0 = time.perf_counter()
    conebot.ik_batch(arm, PB, verify=False)
    t_b = (time.perf_counter() - t0) / N
    rows.append(
        {
            "name": f"IK closed form batched N={N:.0e}, per target",
            "conebot_s": t_b,
            "baseline_s": t_rtb,
            "baseline": "rtb ets().ik_LM per call",
        }
    )
    N2 = 10_000
    t0 = time.perf_counter()
    conebot.ik_numeric_batch(arm, PB[:N2], home)
    t_lb = (time.perf_counter() - t0) / N2
    rows.append(
        {
            "name": "IK LM batched N=1e4, per target",
            "conebot_s": t_lb,
            "baseline_s": t_rtb,
            "baseline": "rtb ets().ik_LM per call",
        }
    )
    return rows
