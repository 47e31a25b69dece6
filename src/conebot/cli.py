"""conebot's command line: parse → convert units → call the library → print text or JSON.

Exit codes: 0 success; 1 a well-formed request that cannot be met (unreachable target,
infeasible order); 2 a usage error (bad flag, bad number, invalid arm or cell file).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

import numpy as np

from conebot.arm import Arm, load_arm, seed_arm
from conebot.dh import chain_jacobian
from conebot.errors import ConebotError, ConfigError, InputError
from conebot.kinematics import fk, frames, jacobian
from conebot.paper import paper_results_chain
from conebot.singularity import singularity_report

EXIT_OK, EXIT_UNMET, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """A command-line value is wrong; printed as one line, exit 2."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (plus a pointer to --help), exit 2."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: error: {message} (see '{self.prog} --help')\n")
        raise SystemExit(EXIT_USAGE)


def _parse_float(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"{what} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise UsageError(f"{what} must be finite, got {text!r}")
    return value


def parse_joints(values: Sequence[str], deg: bool, n: int = 4, flag: str = "Q1..Q4") -> np.ndarray:
    """Parse n joint values from the command line, in degrees when ``deg``, to radians."""
    if len(values) != n:
        raise UsageError(f"{flag}: expected {n} joint values, got {len(values)}: {list(values)}")
    q = np.array([_parse_float(v, f"{flag} value {i + 1}") for i, v in enumerate(values)])
    return np.radians(q) if deg else q


def _arm_from(args: argparse.Namespace) -> Arm:
    return load_arm(args.arm) if getattr(args, "arm", None) else seed_arm()


def _fmt_matrix(m: np.ndarray, width: int = 10, prec: int = 6) -> str:
    return "\n".join("  [" + " ".join(f"{v:{width}.{prec}f}" for v in row) + " ]" for row in m)


def _emit(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    if getattr(args, "json", False):
        print(json.dumps(payload, indent=2, allow_nan=True))
    else:
        print(text)


def _jsonable(x: Any) -> Any:
    arr = np.asarray(x, dtype=float)
    return arr.tolist()


# ---------------------------------------------------------------------------------------------
# commands


def cmd_fk(args: argparse.Namespace) -> int:
    arm = _arm_from(args)
    q = parse_joints(args.q, args.deg)
    T = fk(arm, q)
    F = frames(arm, q)
    origins = F[:, :3, 3]
    text = [
        f"arm: {arm.name}   q [rad] = {np.array2string(q, precision=6)}",
        "T_base_tool (translation in m):",
        _fmt_matrix(T),
        "frame origins [m]:",
    ]
    text += [f"  o{i}: ({o[0]: .6f}, {o[1]: .6f}, {o[2]: .6f})" for i, o in enumerate(origins)]
    _emit(args, {"T": _jsonable(T), "frames": _jsonable(origins)}, "\n".join(text))
    return EXIT_OK


def cmd_jacobian(args: argparse.Namespace) -> int:
    arm = _arm_from(args)
    q = parse_joints(args.q, args.deg)
    J = jacobian(arm, q)
    sv = np.linalg.svd(J, compute_uv=False)
    rank = int(np.linalg.matrix_rank(J))
    text = (
        "geometric Jacobian J (6×4, rows [v; ω] in base, linear rows in m/rad):\n"
        f"{_fmt_matrix(J)}\nsingular values: {np.array2string(sv, precision=6)}\nrank: {rank}"
    )
    _emit(args, {"J": _jsonable(J), "singular_values": _jsonable(sv), "rank": rank}, text)
    return EXIT_OK


def cmd_singularity(args: argparse.Namespace) -> int:
    q = parse_joints(args.q, args.deg)
    if args.paper_table:
        J = chain_jacobian(paper_results_chain(), q)
        sv = np.linalg.svd(J, compute_uv=False)
        rank = int(np.linalg.matrix_rank(J))
        text = (
            "the paper's Results-section table (α1 = 0, no +90° on θ2, γ = 90°; planar):\n"
            f"{_fmt_matrix(J, prec=4)}\nsingular values: {np.array2string(sv, precision=4)}\n"
            f"rank: {rank}  (always ≤ 3 on this table: every joint axis is parallel)"
        )
        _emit(
            args,
            {
                "table": "paper-results",
                "J": _jsonable(J),
                "singular_values": _jsonable(sv),
                "rank": rank,
            },
            text,
        )
        return EXIT_OK
    arm = _arm_from(args)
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
    payload = {
        "rank": rep.rank,
        "singular_values": list(rep.singular_values),
        "task_det": rep.task_det,
        "task_det_closed_form": rep.task_det_closed_form,
        "class": rep.classification,
        "margin": rep.margin_m,
        "margin_unit": "m",
        "distances_m": {"base_axis": d[0], "elbow_stretched": d[1], "elbow_folded": d[2]},
        "condition_number": None if math.isinf(rep.condition_number) else rep.condition_number,
        "manipulability": rep.manipulability,
    }
    _emit(args, payload, text)
    return EXIT_OK


def cmd_symbolic(args: argparse.Namespace) -> int:
    from conebot.symbolic import derive  # sympy is slow to import; only load when asked

    sk = derive()
    which = "J" if args.jacobian else "T04"
    if args.latex:
        print(sk.latex(which))
    else:
        print(sk.text(which))
    return EXIT_OK


# ---------------------------------------------------------------------------------------------
# parser


def _add_q(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "q", nargs="*", metavar="Q", help="four joint angles q1 q2 q3 q4 (rad; deg with --deg)"
    )
    p.add_argument("--deg", action="store_true", help="joint angles are in degrees")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")
    p.add_argument(
        "--arm", metavar="FILE", help="arm TOML file with an [arm] table (default: the paper's arm)"
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="conebot",
        description=(
            "conebot: kinematics and order planning for a 4-DOF soft-serve ice-cream robot.\n"
            "Joint angles are radians unless --deg; lengths are metres."
        ),
        epilog=(
            "examples:\n"
            "  conebot fk 0 0 0 0                 tool pose at home (1.414, 0, 0.586) m\n"
            "  conebot jacobian 10 20 30 15 --deg\n"
            "  conebot singularity 0 0 135 0 --deg   elbow stretched (γ = 45°)\n"
            "  conebot singularity 45 45 32 81 --deg --paper-table   the paper's planar table\n"
            "  conebot symbolic --jacobian --latex"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser(
        "fk",
        help="forward kinematics: tool pose and frame origins",
        description="Print T_base_tool and the origins of frames 0..4.",
    )
    _add_q(p)
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser(
        "jacobian",
        help="6×4 geometric Jacobian, singular values and rank",
        description="Print the geometric Jacobian (rows [v; ω] in base).",
    )
    _add_q(p)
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
    )
    _add_q(p)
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
    )
    p.add_argument("--latex", action="store_true", help="print LaTeX instead of plain text")
    p.add_argument("--jacobian", action="store_true", help="the 6×4 Jacobian instead of T04")
    p.set_defaults(func=cmd_symbolic)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``conebot`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    prog = f"conebot {args.command}"
    try:
        return int(args.func(args))
    except UsageError as exc:
        sys.stderr.write(f"{prog}: error: {exc}\n")
        return EXIT_USAGE
    except (ConfigError, InputError) as exc:
        sys.stderr.write(f"{prog}: error: {exc}\n")
        return EXIT_USAGE
    except ConebotError as exc:
        sys.stderr.write(f"{prog}: {exc}\n")
        return EXIT_UNMET


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
