"""``conebot fk``, ``jacobian``, ``singularity`` and ``symbolic``."""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from conebot.cli.args import (
    EXIT_OK,
    UsageError,
    add_joints,
    add_json,
    add_model,
    arm_from,
    joints,
)
from conebot.cli.output import emit, fmt_matrix, say
from conebot.model.dh import chain_jacobian
from conebot.model.kinematics import fk, frames, jacobian
from conebot.model.singularity import singularity_report
from conebot.paper import paper_results_chain


def cmd_fk(args: argparse.Namespace) -> int:
    """``conebot fk Q1 Q2 Q3 Q4``: the tool pose T_base_tool and the frame origins."""
    arm = arm_from(args)
    q = joints(args.q, args.deg)
    T = fk(arm, q)
    origins = frames(arm, q)[:, :3, 3]
    text = [
        f"arm: {arm.name}   q [rad] = {np.array2string(q, precision=6)}",
        "T_base_tool (translation in m):",
        fmt_matrix(T),
        "frame origins [m]:",
    ]
    text += [f"  o{i}: ({o[0]: .6f}, {o[1]: .6f}, {o[2]: .6f})" for i, o in enumerate(origins)]
    emit(args, {"T": T, "frames": origins}, "\n".join(text))
    return EXIT_OK


def cmd_jacobian(args: argparse.Namespace) -> int:
    """``conebot jacobian Q1 Q2 Q3 Q4``: the 6×4 geometric Jacobian in the base frame."""
    arm = arm_from(args)
    q = joints(args.q, args.deg)
    J = jacobian(arm, q)
    sv = np.linalg.svd(J, compute_uv=False)
    rank = int(np.linalg.matrix_rank(J))
    text = (
        "geometric Jacobian J (6×4, rows [v; ω] in base, linear rows in m/rad):\n"
        f"{fmt_matrix(J)}\nsingular values: {np.array2string(sv, precision=6)}\nrank: {rank}"
    )
    emit(args, {"J": J, "singular_values": sv, "rank": rank}, text)
    return EXIT_OK


def _paper_table(args: argparse.Namespace, q: np.ndarray) -> int:
    J = chain_jacobian(paper_results_chain(), q)
    sv = np.linalg.svd(J, compute_uv=False)
    rank = int(np.linalg.matrix_rank(J))
    text = (
        "the paper's Results-section table (α1 = 0, no +90° on θ2, γ = 90°; planar):\n"
        f"{fmt_matrix(J, prec=4)}\nsingular values: {np.array2string(sv, precision=4)}\n"
        f"rank: {rank}  (always ≤ 3 on this table: every joint axis is parallel)"
    )
    emit(args, {"table": "paper-results", "J": J, "singular_values": sv, "rank": rank}, text)
    return EXIT_OK


def cmd_singularity(args: argparse.Namespace) -> int:
    """``conebot singularity Q1 Q2 Q3 Q4``: the report (or the paper's planar table)."""
    q = joints(args.q, args.deg)
    if args.paper_table:
        if args.arm is not None or args.cell is not None:
            raise UsageError(
                "--paper-table evaluates the paper's own planar table; --arm and "
                "--cell do not apply to it"
            )
        return _paper_table(args, q)
    arm = arm_from(args)
    rep = singularity_report(arm, q)
    d = rep.distances_m
    text = "\n".join(
        [
            f"arm: {arm.name}   q [rad] = {np.array2string(q, precision=6)}",
            "6×4 geometric Jacobian (q as given):",
            f"  singular values: {np.array2string(np.array(rep.singular_values), precision=6)}",
            f"  rank: {rep.rank}   condition number: {rep.condition_number:.6g}"
            f"   manipulability sqrt(det JᵀJ): {rep.manipulability:.6g}",
            "level-cone task Jacobian (3×3, q4 = γ − q2 − q3):",
            f"  det: {rep.task_det:.9g}   closed form −r·a2·a3·sin(q3 − π/2 − γ): "
            f"{rep.task_det_closed_form:.9g}",
            f"  r (signed radial of TCP): {rep.radial_m:.6f} m   elbow angle: "
            f"{math.degrees(rep.elbow_angle):.4f}°   condition number: "
            f"{rep.task_condition_number:.6g}",
            f"distances to singular sets [m]: base axis {d[0]:.6f}, elbow stretched {d[1]:.6f}, "
            f"elbow folded {d[2]:.6f}",
            f"margin: {rep.margin_m:.6f} m   class: {rep.classification}",
        ]
    )
    payload: dict[str, Any] = {
        "rank": rep.rank,
        "singular_values": rep.singular_values,
        "task_det": rep.task_det,
        "task_det_closed_form": rep.task_det_closed_form,
        "class": rep.classification,
        "margin": rep.margin_m,
        "margin_unit": "m",
        "distances_m": {"base_axis": d[0], "elbow_stretched": d[1], "elbow_folded": d[2]},
        "condition_number": rep.condition_number,  # null where infinite (singular)
        "manipulability": rep.manipulability,
    }
    emit(args, payload, text)
    return EXIT_OK


def cmd_symbolic(args: argparse.Namespace) -> int:
    """``conebot symbolic``: the sympy T04 or Jacobian, as text or LaTeX."""
    from conebot.model.symbolic import derive  # sympy is slow to import; only load when asked

    sk = derive()
    which = "J" if args.jacobian else "T04"
    say(sk.latex(which) if args.latex else sk.text(which))
    return EXIT_OK


def register(sub: Any) -> None:
    """Add the kinematics commands to the subparsers ``sub``."""
    p = sub.add_parser(
        "fk",
        help="forward kinematics: tool pose and frame origins",
        description="Print T_base_tool and the origins of frames 0..4.",
        epilog="examples:\n  conebot fk 0 0 0 0                    tool at (1.414, 0, 0.586) m\n"
        "  conebot fk -90 0 0 45 --deg --json\n  conebot fk 0.1 0.2 0.3 0.4 --cell compact",
    )
    add_joints(p)
    add_json(p)
    add_model(p)
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser(
        "jacobian",
        help="6×4 geometric Jacobian, singular values and rank",
        description="Print the geometric Jacobian (rows [v; ω] in base).",
        epilog="examples:\n  conebot jacobian 10 20 30 15 --deg\n"
        "  conebot jacobian 0.1 0.2 0.3 0.4 --json",
    )
    add_joints(p)
    add_json(p)
    add_model(p)
    p.set_defaults(func=cmd_jacobian)

    p = sub.add_parser(
        "singularity",
        help="singularity report: rank, task determinant, class and margin",
        description=(
            "Analyse a configuration: the 6×4 Jacobian's singular values and rank; the "
            "level-cone task Jacobian's determinant against −r·a2·a3·sin(q3 − π/2 − γ); the "
            "class (none, base-axis, elbow-stretched, elbow-folded) and the margin, the "
            "distance in metres to the nearest singular set."
        ),
        epilog="examples:\n  conebot singularity 0 0 135 0 --deg      elbow stretched (γ = 45°)\n"
        "  conebot singularity 45 45 32 81 --deg --paper-table   the paper's planar table",
    )
    add_joints(p)
    add_json(p)
    add_model(p)
    p.add_argument(
        "--paper-table",
        action="store_true",
        help="evaluate on the paper's mistaken planar table instead of the arm",
    )
    p.set_defaults(func=cmd_singularity)

    p = sub.add_parser(
        "symbolic",
        help="symbolic T04 or J (sympy), as text or LaTeX",
        description="Derive T04 (or J with --jacobian) in q1..q4, d1, a2, a3, a4, γ.",
        epilog="examples:\n  conebot symbolic\n  conebot symbolic --jacobian --latex",
    )
    p.add_argument("--latex", action="store_true", help="print LaTeX instead of plain text")
    p.add_argument("--jacobian", action="store_true", help="the 6×4 Jacobian instead of T04")
    p.set_defaults(func=cmd_symbolic)
