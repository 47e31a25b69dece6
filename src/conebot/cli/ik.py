"""``conebot ik`` and ``ik-compare``."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import Any

import numpy as np

from conebot.cli.args import (
    EXIT_OK,
    EXIT_UNMET,
    add_json,
    add_model,
    arm_from,
    bounded,
    floats,
    joints,
)
from conebot.cli.output import emit, say
from conebot.ik import IkSolution, ik, ik_numeric, workspace_excess
from conebot.paper import PAPER_TARGET, reproduce_paper_numeric_ik

IK_COMPARE_MAX_N = 100_000
"""Largest ``ik-compare --n``: 100 000 targets of each kind take about a minute."""


def _solution_json(sol: IkSolution) -> dict[str, Any]:
    return {
        "q": sol.q,
        "branch": sol.branch,
        "within_limits": sol.within_limits,
        "position_error_m": sol.position_error_m,
        "pitch_error_rad": sol.pitch_error_rad,
        "converged": sol.converged,
        "iterations": sol.iterations,
        "time_s": sol.time_s,
        "note": sol.note,
    }


def cmd_ik(args: argparse.Namespace) -> int:
    """``conebot ik X Y Z``: every closed-form branch, or one LM/paper solution from ``--q0``."""
    arm = arm_from(args)
    p = floats(args.p, 3, "X Y Z")
    q0 = joints(args.q0, args.deg, "--q0") if args.q0 is not None else np.zeros(4)
    if args.method == "closed-form":
        sols = ik(arm, p, q_ref=q0 if args.q0 is not None else None)
    else:
        sols = (ik_numeric(arm, p, q0, method="lm" if args.method == "lm" else "paper"),)
    unit, conv = ("deg", np.degrees) if args.deg else ("rad", lambda v: v)
    lines = [
        f"arm: {arm.name}   target p = ({p[0]:g}, {p[1]:g}, {p[2]:g}) m   method: {args.method}",
        f"{'branch':18s} {'q1':>10s} {'q2':>10s} {'q3':>10s} {'q4':>10s}  [{unit}]  "
        f"{'limits':6s} {'pos err [m]':>12s} {'pitch [rad]':>12s} {'iter':>5s} {'time':>9s}",
    ]
    for s in sols:
        qs = " ".join(f"{v:10.6f}" for v in conv(s.q))
        lines.append(
            f"{s.branch:18s} {qs}  {'':5s}  {'ok' if s.within_limits else 'OUT':6s} "
            f"{s.position_error_m:12.3e} {s.pitch_error_rad:12.3e} {s.iterations:5d} "
            f"{s.time_s * 1e6:7.1f}µs"
        )
        if s.note:
            lines.append(f"  note: {s.note}")
    if args.method == "paper" and np.allclose(p, PAPER_TARGET) and not np.any(q0):
        run = reproduce_paper_numeric_ik()
        lines.append(
            f"  the paper printed best error {run.best_error_m:.4f} m at q = "
            f"{np.array2string(run.q_loop, precision=4)} and, after its q4 overwrite, TCP "
            f"{np.array2string(run.tcp_final_paper_model, precision=4)}: conebot reproduces "
            "that run exactly on the paper's own models (FK with α1 read as 1.5708°, a planar "
            "Jacobian; see conebot.paper)"
        )
    emit(
        args,
        {"method": args.method, "solutions": [_solution_json(s) for s in sols]},
        "\n".join(lines),
    )
    failed = [s for s in sols if not s.converged]
    if failed:
        excess = float(workspace_excess(arm, p))
        where = (
            f"; the target lies {excess:.6g} m outside the workspace"
            if excess > 0
            else "; the target is reachable (try the closed form or another --q0)"
        )
        say(
            f"conebot ik: {args.method} did not converge: residual "
            f"{failed[0].position_error_m:.6g} m{where}",
            sys.stderr,
        )
        return EXIT_UNMET
    return EXIT_OK


def cmd_ik_compare(args: argparse.Namespace) -> int:
    """``conebot ik-compare``: closed form vs LM vs the paper's IK on random targets."""
    from tqdm import tqdm

    from conebot.ik.compare import compare_ik

    arm = arm_from(args)

    def progress(it: Any, total: int, desc: str) -> Any:
        return tqdm(it, total=total, desc=desc, file=sys.stderr, disable=None, leave=False)

    rows = compare_ik(arm, n=args.n, seed=args.seed, progress=progress)
    lines = [
        f"arm: {arm.name}   {args.n} reachable and {args.n} unreachable random targets, seed "
        f"{args.seed}; success = FK error ≤ 1e-10 m and ≤ 1e-10 rad",
        f"{'method':20s} {'targets':>7s} {'success':>8s} {'max err [m]':>12s} "
        f"{'median err':>11s} {'median time':>12s} {'iter med/max':>13s} {'rejects':>8s}",
    ]
    for r in rows:
        lines.append(
            f"{r.method:20s} {r.targets:7d} {r.success_rate:8.2%} {r.max_error_m:12.3e} "
            f"{r.median_error_m:11.3e} {r.median_time_s * 1e6:10.2f}µs "
            f"{r.median_iterations:6.0f}/{r.max_iterations:<6d} {r.rejection_rate:8.2%}"
        )
    lines.append("rejects: unreachable targets correctly not reported as solved")
    payload = {
        "arm": arm.name,
        "n": args.n,
        "seed": args.seed,
        "methods": [dataclasses.asdict(r) for r in rows],
    }
    emit(args, payload, "\n".join(lines))
    return EXIT_OK


def register(sub: Any) -> None:
    """Add the IK commands to the subparsers ``sub``."""
    p = sub.add_parser(
        "ik",
        help="inverse kinematics of the level cone: every branch, FK-verified",
        description=(
            "Put the TCP at X Y Z [m] with link 4 level. closed-form (default) returns every "
            "branch (front/back × elbow up/down); lm is Levenberg-Marquardt from --q0; paper "
            "is the paper's method, which fails (its errors are shown honestly). Exit 1 when "
            "the target is unreachable or the solver did not converge."
        ),
        epilog="examples:\n  conebot ik 0.5 0.2 1.3\n  conebot ik 0.6 0.6 0.6 --method paper\n"
        "  conebot ik 1.2 0.3 1.1 --method lm --q0 10 20 30 0 --deg --json\n"
        "  conebot ik 0.3 -0.1 0.3 --cell compact",
    )
    p.add_argument("p", nargs="*", metavar="X Y Z", help="target TCP position [m]")
    p.add_argument("--method", choices=["closed-form", "lm", "paper"], default="closed-form")
    p.add_argument(
        "--q0",
        nargs="*",
        metavar="Q",
        help="initial guess (lm, paper) or reference for sorting (closed-form)",
    )
    p.add_argument("--deg", action="store_true", help="--q0 and printed angles in degrees")
    add_json(p)
    add_model(p)
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser(
        "ik-compare",
        help="compare closed-form, LM and the paper's IK on random targets",
        description="Success rate, errors, time and iterations per IK method, and the rate "
        "of correct rejection of unreachable targets.",
        epilog="examples:\n  conebot ik-compare --n 1000\n"
        "  conebot ik-compare --n 10000 --seed 3 --json",
    )
    p.add_argument(
        "--n",
        type=bounded(int, 1, IK_COMPARE_MAX_N),
        default=10_000,
        help=f"targets of each kind, 1..{IK_COMPARE_MAX_N} (default 10000)",
    )
    p.add_argument(
        "--seed", type=bounded(int, 0, 2**63 - 1), default=0, help="random seed ≥ 0 (default 0)"
    )
    add_json(p)
    add_model(p)
    p.set_defaults(func=cmd_ik_compare)
