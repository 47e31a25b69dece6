"""conebot benchmarks: ratios against named baselines measured in the same run.

Usage:  python benchmarks/run.py [--quick] [--json FILE]

Baselines: pinocchio (C++, called from Python) and robotics-toolbox-python's ETS (C++ core,
``robot.ets()`` cached as its docs advise). Times are the best of several repeats, or (rows
with a spread) the median of rounds that interleave conebot and its baseline; the spread is
± half the range over the rounds, conebot / baseline.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import platform
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent.parent / "tests"))

from oracles import pin_model, rtb_robot
from timing import best, interleaved

import conebot

GROUPS = ("kinematics", "ik", "planning", "paths", "collision", "viz", "dynamics")


def load_group(name: str) -> Callable[[bool], list[dict[str, object]]]:
    """The benchmark function of a group; exits loudly when the group cannot import."""
    if name == "kinematics":
        return bench_kinematics
    try:
        module = importlib.import_module(f"bench_{name}")
    except ImportError as exc:
        raise SystemExit(
            f"benchmarks: group '{name}' cannot run: {exc} "
            "(install the baselines: pip install -e '.[test,bench]')"
        ) from None
    fn: Callable[[bool], list[dict[str, object]]] = getattr(module, f"bench_{name}")
    return fn


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--quick", action="store_true", help="fewer repetitions, N = 1e5 instead of 1e6"
    )
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    ap.add_argument("--only", choices=GROUPS, help="run one group")
    args = ap.parse_args()
    rows: list[dict[str, object]] = []
    for name in GROUPS:
        if args.only and name != args.only:
            continue
        rows += load_group(name)(args.quick)
    print(
        f"\nmachine: {platform.machine()}, python {platform.python_version()}, "
        f"numpy {np.__version__}"
    )
    print(f"{'benchmark':46s} {'conebot':>12s} {'baseline':>12s} {'ratio':>8s}  baseline name")
    for r in rows:
        print(
            f"{r['name']:46s} {fmt(r['conebot_s'])} {fmt(r.get('baseline_s'))} "
            f"{ratio(r):>8s}  {r.get('baseline', '')}"
            + (f"  [spread {r['spread']}]" if r.get("spread") else "")
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


def fmt(t: object) -> str:
    if t is None:
        return f"{'-':>12s}"
    t = float(t)  # type: ignore[arg-type]
    if t < 1e-6:
        return f"{t * 1e9:9.1f} ns"
    if t < 1e-3:
        return f"{t * 1e6:9.2f} µs"
    return f"{t * 1e3:9.2f} ms"


def ratio(r: dict[str, object]) -> str:
    """baseline / conebot: > 1 means conebot is faster."""
    if r.get("baseline_s") is None:
        return "-"
    return f"{float(r['baseline_s']) / float(r['conebot_s']):7.2f}x"  # type: ignore[arg-type]


def bench_kinematics(quick: bool) -> list[dict[str, object]]:
    import pinocchio as pin

    arm = conebot.seed_arm()
    model = pin_model(arm)
    data = model.createData()
    fid = model.getFrameId("tcp")
    ets = rtb_robot(arm).ets()
    rng = np.random.default_rng(0)
    q = rng.uniform(-math.pi, math.pi, 4)
    n_call = 2000 if quick else 20000

    def pin_fk() -> np.ndarray:
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[fid].homogeneous

    def pin_jac() -> np.ndarray:
        return pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)

    rows: list[dict[str, object]] = []
    rows.append(
        {
            "name": "FK per call",
            "conebot_s": best(lambda: conebot.fk(arm, q), n_call),
            "baseline_s": best(pin_fk, n_call),
            "baseline": "pinocchio framesForwardKinematics",
        }
    )
    rows.append(
        {
            "name": "FK per call (vs rtb)",
            "conebot_s": rows[-1]["conebot_s"],
            "baseline_s": best(lambda: ets.fkine(q), n_call),
            "baseline": "rtb ets().fkine",
        }
    )
    rows.append(
        {
            "name": "J per call",
            "conebot_s": best(lambda: conebot.jacobian(arm, q), n_call),
            "baseline_s": best(pin_jac, n_call),
            "baseline": "pinocchio computeFrameJacobian",
        }
    )
    rows.append(
        {
            "name": "J per call (vs rtb)",
            "conebot_s": rows[-1]["conebot_s"],
            "baseline_s": best(lambda: ets.jacob0(q), n_call),
            "baseline": "rtb ets().jacob0",
        }
    )

    # Python-loop baselines: per-configuration cost does not depend on N; measure on 2000.
    Qloop = rng.uniform(-math.pi, math.pi, (2000, 4))

    def pin_loop_fk() -> None:
        for qq in Qloop:
            pin.framesForwardKinematics(model, data, qq)
            data.oMf[fid].homogeneous  # noqa: B018

    def pin_loop_j() -> None:
        for qq in Qloop:
            pin.computeFrameJacobian(model, data, qq, fid, pin.LOCAL_WORLD_ALIGNED)

    pin_j_per = best(pin_loop_j, 1, 3) / len(Qloop)
    for n in (1000, 100_000 if quick else 1_000_000):
        Q = rng.uniform(-math.pi, math.pi, (n, 4))
        reps = max(1, int(2e5 // n))

        def fk_n(Q: np.ndarray = Q, reps: int = reps) -> None:
            for _ in range(reps):
                conebot.fk(arm, Q)

        m = interleaved(
            {"fk": (fk_n, n * reps), "pin": (pin_loop_fk, len(Qloop))}, repeat=3 if quick else 7
        )
        t_j = best(lambda Q=Q: conebot.jacobian(arm, Q), reps, 3) / n
        rows.append(
            {
                "name": f"FK batched N={n:.0e}, per config",
                "conebot_s": m["fk"][0],
                "baseline_s": m["pin"][0],
                "baseline": "pinocchio, Python loop",
                "spread": f"±{m['fk'][1] / 2:.0%} / ±{m['pin'][1] / 2:.0%}",
            }
        )
        rows.append(
            {
                "name": f"J batched N={n:.0e}, per config",
                "conebot_s": t_j,
                "baseline_s": pin_j_per,
                "baseline": "pinocchio, Python loop",
            }
        )
    return rows


if __name__ == "__main__":
    raise SystemExit(main())
