"""conebot's command line: parse → convert units → call the library → print text or JSON.

Exit codes: 0 success; 1 a well-formed request that cannot be met (unreachable target,
infeasible order); 2 a usage error (bad flag, bad number, invalid arm or cell file).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from conebot.arm import Arm, load_arm, seed_arm
from conebot.cell import Cell, SsmParams, load_cell, parse_order
from conebot.contacts import Contact, check_plan_collisions
from conebot.dh import chain_jacobian
from conebot.errors import ConebotError, ConfigError, InfeasibleError, InputError, OrderError
from conebot.ik import IkSolution, ik, ik_numeric, workspace_excess
from conebot.kinematics import fk, frames, jacobian
from conebot.obstacles import MovingSphere, load_track_csv, parse_sphere_spec
from conebot.paper import PAPER_TARGET, paper_results_chain, reproduce_paper_numeric_ik
from conebot.planner import Plan, plan_order
from conebot.singularity import singularity_report
from conebot.ssm import monitor_plan
from conebot.trajectory import LAWS
from conebot.verify import VerificationReport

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


def _solution_json(sol: IkSolution) -> dict[str, Any]:
    return {
        "q": [float(v) for v in sol.q],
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
    arm = _arm_from(args)
    p = np.array([_parse_float(v, f"X Y Z value {i + 1}") for i, v in enumerate(args.p)])
    if len(p) != 3:
        raise UsageError(f"X Y Z: expected 3 coordinates in metres, got {len(p)}: {args.p}")
    q0 = parse_joints(args.q0, args.deg, flag="--q0") if args.q0 is not None else np.zeros(4)
    if args.method == "closed-form":
        sols = ik(arm, p, q_ref=q0 if args.q0 is not None else None)
    else:
        sols = (ik_numeric(arm, p, q0, method="lm" if args.method == "lm" else "paper"),)
    unit, conv = ("deg", np.degrees) if args.deg else ("rad", lambda v: v)
    lines = [
        f"arm: {arm.name}   target p = ({p[0]:g}, {p[1]:g}, {p[2]:g}) m   method: {args.method}"
    ]
    lines.append(
        f"{'branch':18s} {'q1':>10s} {'q2':>10s} {'q3':>10s} {'q4':>10s}  [{unit}]  "
        f"{'limits':6s} {'pos err [m]':>12s} {'pitch [rad]':>12s} {'iter':>5s} {'time':>9s}"
    )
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
    _emit(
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
        sys.stderr.write(
            f"conebot ik: {args.method} did not converge: residual "
            f"{failed[0].position_error_m:.6g} m{where}\n"
        )
        return EXIT_UNMET
    return EXIT_OK


def cmd_ik_compare(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from conebot.ik_compare import compare_ik

    if args.n < 1:
        raise UsageError(f"--n must be ≥ 1, got {args.n}")
    arm = _arm_from(args)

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
    _emit(args, payload, "\n".join(lines))
    return EXIT_OK


def _cell_from(args: argparse.Namespace) -> Cell:
    return load_cell(args.cell)


def _plan_json(plan: Plan, report: VerificationReport) -> dict[str, Any]:
    return {
        "order": list(plan.order),
        "feasible": report.ok,
        "cycle_time_s": plan.cycle_time_s,
        "law": plan.law,
        "cone_slowdown_s": plan.cone_slowdown_s,
        "segments": [
            {"from": sg.origin, "to": sg.target, "start_s": sg.start_s,
             "duration_s": sg.duration_s, "q_from": sg.q_from.tolist(), "q_to": sg.q_to.tolist()}
            for sg in plan.moves
        ],
        "dwells": [
            {"station": sg.origin, "start_s": sg.start_s, "duration_s": sg.duration_s}
            for sg in plan.segments if sg.kind == "dwell"
        ],
        "branches": dict(zip([a for a, _ in plan.arrivals], plan.branches, strict=True)),
        "checks": {
            "limits_ok": report.limits_ok,
            "level_error_max_rad": report.level_error_max_rad,
            "min_singularity_margin": report.min_singularity_margin_m,
            "max_cone_accel_mps2": None if math.isnan(report.max_cone_accel_mps2)
            else report.max_cone_accel_mps2,
            "max_velocity_ratio": report.max_velocity_ratio,
            "max_acceleration_ratio": report.max_acceleration_ratio,
            "max_jerk_ratio": None if math.isinf(report.max_jerk_ratio) else report.max_jerk_ratio,
            "samples": report.samples,
            **report.checks,
        },
    }  # fmt: skip


def _plan_text(plan: Plan, report: VerificationReport, cell: Cell) -> str:
    lines = [
        f"order: {' → '.join(plan.order)} (flavor 1 at the bottom)   cell: {cell.name}   "
        f"law: {plan.law}",
        f"{'#':>2s}  {'from → to':26s} {'start [s]':>9s} {'move [s]':>9s} {'dwell [s]':>9s} "
        f"{'done at [s]':>11s}  dwell",
    ]
    segs = list(plan.segments)
    k = 0
    for i, sg in enumerate(segs):
        if sg.kind != "move":
            continue
        k += 1
        nxt = segs[i + 1] if i + 1 < len(segs) and segs[i + 1].kind == "dwell" else None
        dwell = nxt.duration_s if nxt else 0.0
        done = sg.start_s + sg.duration_s + dwell
        lines.append(
            f"{k:2d}  {sg.origin + ' → ' + sg.target:26s} {sg.start_s:9.3f} {sg.duration_s:9.3f} "
            f"{dwell:9.3f} {done:11.3f}  {nxt.label if nxt else ''}"
        )
    lines.append(
        f"cycle time: {plan.cycle_time_s:.3f} s (limit {cell.max_cycle_s:g} s)"
        + (
            f"; the cone acceleration bound costs {plan.cone_slowdown_s:.3f} s"
            if cell.cone_accel_max_mps2 is not None
            else ""
        )
    )
    if any(b != "joints" for b in plan.branches):
        lines.append(
            "IK branches: "
            + ", ".join(f"{a}={b}" for (a, _), b in zip(plan.arrivals, plan.branches, strict=True))
        )
    cone = (
        f"{report.max_cone_accel_mps2:.4f} m/s² (limit {cell.cone_accel_max_mps2:g})"
        if cell.cone_accel_max_mps2 is not None
        else "not bounded"
    )
    lines += [
        f"verifier ({report.samples} samples, ≤ 1 ms apart, plus every law breakpoint): "
        + ("PASS" if report.ok else "FAIL"),
        f"  joint limits {'ok' if report.limits_ok else 'VIOLATED'}: peak |q̇|/v "
        f"{report.max_velocity_ratio:.3f}, |q̈|/a {report.max_acceleration_ratio:.3f}, "
        f"|q⃛|/j {report.max_jerk_ratio:.3f}",
        f"  level error max {report.level_error_max_rad:.2e} rad;  singularity margin min "
        f"{report.min_singularity_margin_m:.4f} m (required {cell.singularity_margin_m:g});  "
        f"cone acceleration max {cone}",
    ]
    lines += [f"  FAILED: {f}" for f in report.failures]
    return "\n".join(lines)


def _write_csv(path: str, plan: Plan, dt: float) -> None:
    t, q, qd, qdd = plan.sample(dt)
    header = ",".join(["t"] + [f"{n}{j}" for n in ("q", "qd", "qdd") for j in range(1, 5)])
    data = np.column_stack([t, q, qd, qdd])
    try:
        np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.10g")
    except OSError as exc:
        raise UsageError(f"--csv {path}: cannot write ({exc.strerror or exc})") from None


def cmd_order(args: argparse.Namespace) -> int:
    from conebot.verify import verify_plan

    cell = _cell_from(args)
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise UsageError(f"--dt must be finite and > 0, got {args.dt}")
    order = parse_order(cell, args.flavors, where="FLAVOR arguments")
    try:
        plan = plan_order(order, cell, law=args.law, verify=False)
        report = verify_plan(plan, cell)  # the independent check, run once, shown below
        if not report.ok:
            raise InfeasibleError(
                f"order {' '.join(order)}: the plan fails verification: "
                + "; ".join(report.failures)
            )
    except InfeasibleError as exc:
        if args.json:
            print(json.dumps({"order": list(order), "feasible": False, "reason": str(exc)}))
        raise
    if args.csv:
        _write_csv(args.csv, plan, args.dt)
    payload, text = _plan_json(plan, report), _plan_text(plan, report, cell)
    obstacles = [parse_sphere_spec(s, f"person{k + 1}") for k, s in enumerate(args.obstacle or [])]
    safe = None
    if args.ssm:
        safe = monitor_plan(plan, cell, obstacles)
        payload["events"] = [
            {"kind": e.kind, "t_s": e.t_s, "plan_time_s": e.plan_time_s,
             "separation_m": e.separation_m, "protective_distance_m": e.protective_distance_m,
             "obstacle": e.obstacle}
            for e in safe.events
        ]  # fmt: skip
        payload["delay_s"] = safe.delay_s
        payload["safe_cycle_time_s"] = safe.cycle_time_s
        moving = safe.rate > 0
        gap = safe.separation_m - safe.protective_m
        payload["min_margin_to_protective_m"] = float(np.min(gap[moving])) if moving.any() else None
        text += (
            f"\nspeed-and-separation monitoring ({len(obstacles)} person(s), tick "
            f"{1000 * SsmParams().tick_s:g} ms): cycle {safe.cycle_time_s:.3f} s, delay "
            f"{safe.delay_s:.3f} s"
        )
        for e in safe.events:
            text += (
                f"\n  {e.t_s:8.3f} s  {e.kind:10s} separation {e.separation_m:.3f} m, "
                f"S_p {e.protective_distance_m:.3f} m ({e.obstacle})"
            )
    elif obstacles and not (args.animate or args.html):
        raise UsageError("--obstacle needs --ssm, --animate or --html (or use 'conebot collide')")
    pictures = _order_pictures(args, plan, cell, obstacles, safe)
    if pictures:
        payload["pictures"] = pictures
        text += "".join(f"\nwrote {p}" for p in pictures)
    _emit(args, payload, text)
    return EXIT_OK


def _viz() -> Any:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise UsageError("pictures need the viz extra: pip install 'conebot[viz]'") from None
    import conebot.viz.render as render

    return render


def _size(text: str | None, default: tuple[int, int]) -> tuple[int, int]:
    if text is None:
        return default
    from conebot.viz.scene import parse_size

    try:
        return parse_size(text)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _order_pictures(args: argparse.Namespace, plan: Plan, cell: Cell,
                    obstacles: list[MovingSphere], safe: Any) -> list[str]:  # fmt: skip
    out: list[str] = []
    if not (args.plot or args.animate or args.html):
        return out
    render = _viz()
    if args.plot:
        p = render.render_profiles(plan, cell, args.plot, size=_size(args.size, (1100, 900)))
        companion = p.with_name(p.stem + "_tcp" + p.suffix)
        render.render_tcp(plan, cell, companion, size=_size(None, (1100, 500)))
        out += [str(p), str(companion)]
    if args.animate:
        from tqdm import tqdm

        from conebot.viz.animate import animate_cycle

        def bar(it: Any, total: int) -> Any:
            return tqdm(it, total=total, desc="rendering", unit="frame", file=sys.stderr,
                        disable=None)  # fmt: skip

        path, _ = animate_cycle(plan, cell, args.animate, fps=args.fps, speed=args.speed,
                                obstacles=obstacles, safe=safe, size=_size(args.size, (640, 560)),
                                progress=bar)  # fmt: skip
        out.append(str(path))
    if args.html:
        from conebot.viz.html import write_html

        try:
            import plotly  # noqa: F401
        except ImportError:
            raise UsageError("--html needs plotly: pip install 'conebot[viz]'") from None
        path, _ = write_html(plan, cell, args.html, obstacles=obstacles, safe=safe)
        out.append(str(path))
    return out


def cmd_show(args: argparse.Namespace) -> int:
    cell = _cell_from(args)
    q = parse_joints(args.q, args.deg)
    render = _viz()
    path = render.render_arm(cell, q, args.output, size=_size(args.size, (800, 700)),
                             frames=args.frames)  # fmt: skip
    print(f"wrote {path}")
    return EXIT_OK


def cmd_workspace(args: argparse.Namespace) -> int:
    cell = _cell_from(args)
    render = _viz()
    path = render.render_workspace(cell, args.output, size=_size(args.size, (900, 750)))
    print(f"wrote {path}")
    return EXIT_OK


def cmd_serve(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    cell = _cell_from(args)
    source = "<stdin>" if args.file == "-" else args.file
    try:
        text = sys.stdin.read() if args.file == "-" else Path(args.file).read_text("utf-8")
    except OSError as exc:
        raise UsageError(f"{source}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise UsageError(f"{source}: not UTF-8 text") from None
    lines = [
        (n, ln.split("#", 1)[0].replace(",", " ").split())
        for n, ln in enumerate(text.splitlines(), 1)
    ]
    jobs = [(n, words) for n, words in lines if words]
    served: list[dict[str, Any]] = []
    rejected: list[dict[str, Any]] = []
    t = 0.0
    q_end = cell.station("home").q
    for n, words in tqdm(jobs, desc="serving", unit="order", file=sys.stderr, disable=None):
        where = f"{source}:{n}"
        try:
            order = parse_order(cell, words, where=where)
            plan = plan_order(order, cell, law=args.law, home_q=q_end)  # start where we are
        except ConebotError as exc:
            rejected.append({"line": n, "text": " ".join(words), "reason": str(exc)})
            sys.stderr.write(f"conebot serve: {exc} — skipped\n")
            continue
        q_end = plan.arrivals[-1][1]
        served.append(
            {"line": n, "order": list(plan.order), "start_s": t, "cycle_time_s": plan.cycle_time_s}
        )
        t += plan.cycle_time_s
    rate = 3600.0 * len(served) / t if t > 0 else 0.0
    out = [f"{'line':>5s}  {'order':34s} {'start [s]':>10s} {'cycle [s]':>10s}"]
    out += [
        f"{r['line']:5d}  {' '.join(r['order']):34s} {r['start_s']:10.3f} {r['cycle_time_s']:10.3f}"
        for r in served
    ]
    out.append(
        f"served {len(served)} order(s) in {t:.3f} s: {rate:.1f} orders/hour; "
        f"rejected {len(rejected)} line(s)"
    )
    out += [f"  {r['reason']}" for r in rejected]
    _emit(
        args,
        {
            "cell": cell.name,
            "served": served,
            "rejected": rejected,
            "total_time_s": t,
            "orders_per_hour": rate,
        },
        "\n".join(out),
    )
    return EXIT_OK if not rejected else EXIT_UNMET


def _obstacles_from(args: argparse.Namespace) -> list[MovingSphere]:
    obstacles = [parse_sphere_spec(s, f"sphere{k + 1}") for k, s in enumerate(args.sphere or [])]
    if args.track:
        if args.radius is None:
            raise UsageError("--track needs --radius R (the sphere radius in metres)")
        obstacles.append(load_track_csv(args.track, args.radius))
    elif args.radius is not None:
        raise UsageError("--radius only applies with --track FILE.csv")
    return obstacles


def _contact_json(c: Contact | None) -> dict[str, Any] | None:
    if c is None:
        return None
    return {
        "t_s": c.start_s,
        "link": c.link,
        "obstacle": c.obstacle,
        "distance_m": c.min_distance_m,
    }


def cmd_collide(args: argparse.Namespace) -> int:
    cell = _cell_from(args)
    obstacles = _obstacles_from(args)
    order = parse_order(cell, args.flavors, where="FLAVOR arguments")
    plan = plan_order(order, cell)
    rep = check_plan_collisions(plan, cell, obstacles)
    payload = {
        "collision_free": rep.collision_free,
        "first_contact": _contact_json(rep.first_contact),
        "min_distance_m": rep.min_distance_m,
        "min_distance_t_s": rep.min_distance_t_s,
        "min_distance_pair": list(rep.min_distance_pair),
        "intervals": [
            {"start_s": c.start_s, "end_s": c.end_s, "link": c.link, "obstacle": c.obstacle,
             "min_distance_m": c.min_distance_m}
            for c in rep.intervals
        ],
        "cycle_time_s": plan.cycle_time_s,
    }  # fmt: skip
    lines = [
        f"order: {' → '.join(plan.order)}   cell: {cell.name}   cycle {plan.cycle_time_s:.3f} s   "
        f"obstacles: {', '.join(o.name for o in obstacles) or 'static only'}",
        ("collision-free" if rep.collision_free else f"{len(rep.intervals)} contact interval(s)")
        + f"; minimum clearance {rep.min_distance_m:.4f} m at t = {rep.min_distance_t_s:.3f} s "
        f"({rep.min_distance_pair[0]} ↔ {rep.min_distance_pair[1]})",
    ]
    for c in rep.intervals:
        lines.append(
            f"  {c.start_s:9.4f} – {c.end_s:9.4f} s  {c.link:6s} ↔ {c.obstacle:12s} "
            f"deepest {c.min_distance_m:.4f} m"
        )
    lines.append(
        f"continuous check: proven bound on relative motion, {rep.evaluations} pair "
        "distances evaluated"
    )
    _emit(args, payload, "\n".join(lines))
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
            "  conebot order vanilla chocolate mango    serve an order on the paper's cell\n"
            "  conebot fk 0 0 0 0                 tool pose at home (1.414, 0, 0.586) m\n"
            "  conebot jacobian 10 20 30 15 --deg\n"
            "  conebot singularity 0 0 135 0 --deg   elbow stretched (γ = 45°)\n"
            "  conebot singularity 45 45 32 81 --deg --paper-table   the paper's planar table\n"
            "  conebot symbolic --jacobian --latex\n"
            "  conebot ik 0.5 0.2 1.3                 all four level-cone IK branches\n"
            "  conebot ik-compare --n 1000"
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
        "ik",
        help="inverse kinematics of the level cone: every branch, FK-verified",
        description=(
            "Put the TCP at X Y Z [m] with link 4 level. closed-form (default) returns every "
            "branch (front/back × elbow up/down); lm is Levenberg-Marquardt from --q0; paper "
            "is the paper's method, which fails (its errors are shown honestly). Exit 1 when "
            "the target is unreachable or the solver did not converge."
        ),
        epilog="examples:\n  conebot ik 0.5 0.2 1.3\n  conebot ik 0.6 0.6 0.6 --method paper\n"
        "  conebot ik 1.2 0.3 1.1 --method lm --q0 10 20 30 0 --deg --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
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
    p.add_argument("--json", action="store_true", help="print JSON (angles always in rad)")
    p.add_argument("--arm", metavar="FILE", help="arm TOML file (default: the paper's arm)")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser(
        "ik-compare",
        help="compare closed-form, LM and the paper's IK on random targets",
        description="Success rate, errors, time and iterations per IK method, and the rate "
        "of correct rejection of unreachable targets.",
    )
    p.add_argument("--n", type=int, default=10_000, help="targets of each kind (default 10000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--arm", metavar="FILE", help="arm TOML file (default: the paper's arm)")
    p.set_defaults(func=cmd_ik_compare)

    p = sub.add_parser(
        "order",
        help="serve one order: plan, verify and print the timeline (the main job)",
        description=(
            "Plan one order cycle: home → cone → each flavor (flavor 1 at the bottom) → "
            "customer → home, minimum-time, the cone level all the way, and check it with the "
            "independent verifier. Exit 1 when the order cannot be served (over the cell's "
            "cycle limit, or infeasible), 2 for a bad flavor, cell or flag."
        ),
        epilog=(
            "examples:\n  conebot order vanilla chocolate mango\n"
            "  conebot order mango --cell compact --json\n"
            "  conebot order vanilla vanilla --law trapezoid --csv cycle.csv --dt 0.005"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("flavors", nargs="*", metavar="FLAVOR", help="1 to 3 flavors, bottom first")
    p.add_argument(
        "--cell",
        default="default",
        help="cell TOML file, or a shipped cell: default (the paper's), compact",
    )
    p.add_argument(
        "--law",
        choices=list(LAWS),
        default=None,
        help="time law (default: the strongest the cell's limits need)",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--csv", metavar="FILE", help="write the sampled trajectory as CSV")
    p.add_argument("--dt", type=float, default=0.01, help="CSV sample step in s (default 0.01)")
    p.add_argument(
        "--obstacle",
        action="append",
        metavar="SPEC",
        help="a person as a moving sphere X0,Y0,Z0:X1,Y1,Z1:R:T0:T1 (with --ssm)",
    )
    p.add_argument(
        "--ssm",
        action="store_true",
        help="re-time the plan with speed-and-separation monitoring (ISO/TS 15066)",
    )
    p.add_argument(
        "--plot",
        metavar="FILE.png",
        help="joint profiles (and FILE_tcp.png: TCP path, cone acceleration)",
    )
    p.add_argument("--animate", metavar="FILE.gif|FILE.mp4", help="animate the whole cycle")
    p.add_argument("--fps", type=float, default=20.0, help="animation frames per second")
    p.add_argument(
        "--speed", type=float, default=1.0, help="animation speed-up factor (1 = real plan time)"
    )
    p.add_argument("--html", metavar="FILE.html", help="self-contained interactive 3-D viewer")
    p.add_argument("--size", metavar="WxH", help="picture size in pixels, e.g. 800x600")
    p.set_defaults(func=cmd_order)

    p = sub.add_parser(
        "show",
        help="draw the arm at a configuration in its cell (PNG, SVG, PDF, JPEG)",
        description="Draw the arm in 3-D: links in their own colours, joints, the cone, the "
        "cell's stations, boxes and floor, optional DH frame triads; equal axis scaling.",
        epilog="example:\n  conebot show 30 20 40 0 --deg --frames -o arm.png",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_q(p)
    p.add_argument("--frames", action="store_true", help="draw the DH frame triads")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="image to write")
    p.add_argument("--cell", default="default", help="cell TOML file or shipped cell name")
    p.add_argument("--size", metavar="WxH", help="picture size in pixels (default 800x700)")
    p.set_defaults(func=cmd_show)

    p = sub.add_parser(
        "workspace",
        help="map of the level-cone workspace coloured by singularity margin",
        description="The reachable region of the TCP with the cone level, in the arm's "
        "vertical plane, coloured by the best singularity margin over the IK branches, with "
        "the singular sets and the stations.",
    )
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="image to write")
    p.add_argument("--cell", default="default", help="cell TOML file or shipped cell name")
    p.add_argument("--size", metavar="WxH", help="picture size in pixels (default 900x750)")
    p.set_defaults(func=cmd_workspace)

    p = sub.add_parser(
        "serve",
        help="serve orders one after another from a file (one order per line)",
        description=(
            "Read one order per line (flavors separated by spaces or commas; # starts a "
            "comment) and serve them back to back, each cycle starting where the last ended. "
            "A bad line is reported with its line number and skipped; the others are served."
        ),
        epilog="example:\n  printf 'vanilla\\nchocolate mango\\n' | conebot serve -",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", nargs="?", default="-", metavar="FILE", help="orders file, - for stdin")
    p.add_argument("--cell", default="default", help="cell TOML file or shipped cell name")
    p.add_argument("--law", choices=list(LAWS), default=None, help="time law")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser(
        "collide",
        help="continuous-time contact report of an order against moving spheres and the cell",
        description=(
            "Plan the order, then check every instant (not just samples) for contact between "
            "the links, the cone and: moving spheres (--sphere, --track), the cell's boxes and "
            "floor, and the arm itself. Exit 0 with the report either way."
        ),
        epilog=(
            "examples:\n  conebot collide mango --sphere=-1,1,2.5:0.5,1,2.5:0.25:0:20\n"
            "  conebot collide vanilla chocolate --track person.csv --radius 0.2 --json\n"
            "a sphere spec is X0,Y0,Z0:X1,Y1,Z1:R:T0:T1 (m, m, m, s, s): from (X0,Y0,Z0) at T0 to "
            "(X1,Y1,Z1) at T1;\nwrite --sphere=SPEC when X0 is negative."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("flavors", nargs="*", metavar="FLAVOR", help="1 to 3 flavors, bottom first")
    p.add_argument("--cell", default="default", help="cell TOML file or shipped cell name")
    p.add_argument(
        "--sphere",
        action="append",
        metavar="SPEC",
        help="a sphere moving at constant velocity (repeatable)",
    )
    p.add_argument("--track", metavar="FILE.csv", help="a recorded track: rows t, x, y, z")
    p.add_argument("--radius", type=float, help="radius of the --track sphere [m]")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_collide)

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
    except (ConfigError, InputError, OrderError) as exc:
        sys.stderr.write(f"{prog}: error: {exc}\n")
        return EXIT_USAGE
    except ConebotError as exc:
        sys.stderr.write(f"{prog}: {exc}\n")
        return EXIT_UNMET


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
