"""``conebot simulate``: replay an order's plan in MuJoCo and say what the cone went through."""

from __future__ import annotations

import argparse
import os
from dataclasses import replace
from typing import Any

from conebot.cli.args import (
    EXIT_OK,
    EXIT_UNMET,
    UsageError,
    add_cell,
    add_json,
    add_law,
    add_people,
    bounded,
    cell_from,
    flag,
    people_from,
)
from conebot.cli.output import emit
from conebot.cli.replay import add_record, check_record, open_recorder
from conebot.planning import parse_order, plan_order

CONTROLS = ("ff", "pd")


def _result_json(res: Any) -> dict[str, Any]:
    return {
        "control": res.control,
        "verdict": res.verdict,
        "steps": int(res.t.size),
        "tracking_error_mrad": (res.tracking_error_rad * 1e3).tolist(),
        "peak_torque_nm": res.peak_torque_nm.tolist(),
        "torque_limit_nm": res.torque_limit_nm.tolist(),
        "peak_torque_ratio": (res.peak_torque_nm / res.torque_limit_nm).tolist(),
        "saturated_steps": list(res.saturated_steps),
        "tilt_max_deg": res.tilt_max_deg,
        "tcp_accel_max_mps2": res.tcp_accel_max_mps2,
        "tcp_accel_bound_mps2": res.accel_bound_mps2,
        "contacts": [
            {
                "geom1": c.geom1,
                "geom2": c.geom2,
                "start_s": c.start_s,
                "end_s": c.end_s,
                "min_distance_m": c.min_distance_m,
            }
            for c in res.contacts
        ],
        "wall_s": res.wall_s,
    }


def _j(values: Any, fmt: str) -> str:
    return ", ".join(fmt.format(x) for x in values)


def _text(res: Any, cycle_s: float) -> str:
    j = _j
    bound = res.accel_bound_mps2
    lines = [
        f"simulated {cycle_s:.3f} s in MuJoCo ({res.t.size} steps of 1 ms, control {res.control},"
        f" {cycle_s / res.wall_s:.1f}x real time): {res.verdict}",
        f"  tracking error max [mrad]: {j(res.tracking_error_rad * 1e3, '{:.4f}')}",
        f"  peak torque / limit: {j(res.peak_torque_nm / res.torque_limit_nm, '{:.3f}')}"
        f"  (saturated steps {', '.join(str(s) for s in res.saturated_steps)})",
        f"  cone tilt max {res.tilt_max_deg:.4g} deg;  TCP acceleration max "
        f"{res.tcp_accel_max_mps2:.4f} m/s²" + (f" (bound {bound:g})" if bound else ""),
        f"  contacts: {len(res.contacts)}",
    ]
    lines += [
        f"    {c.geom1} ↔ {c.geom2} from {c.start_s:.3f} to {c.end_s:.3f} s "
        f"({c.min_distance_m:.4g} m)"
        for c in res.contacts
    ]
    return "\n".join(lines)


class _Replayed:
    """The plan's timeline carrying the simulated joint angles (for conebot's renderer)."""

    def __init__(self, plan: Any, res: Any) -> None:
        self._plan, self._res = plan, res

    def __getattr__(self, name: str) -> Any:
        return getattr(self._plan, name)

    def evaluate(self, t: Any, side: str = "right") -> tuple[Any, Any, Any, Any]:
        import numpy as np

        ta = np.asarray(t, dtype=np.float64)
        q = np.stack([np.interp(ta, self._res.t, self._res.q[:, j]) for j in range(4)], -1)
        z = np.zeros_like(q)
        return q, z, z, z


def fallback_video(plan: Any, res: Any, cell: Any, path: str, fps: float) -> None:
    """The simulated motion drawn by :func:`conebot.viz.animate.animate_cycle` (matplotlib)."""
    from conebot.viz.animate import animate_cycle

    with flag("--video"):
        animate_cycle(_Replayed(plan, res), cell, path, fps=fps)  # type: ignore[arg-type]


def cmd_simulate(args: argparse.Namespace) -> int:
    """``conebot simulate``: replay an order in MuJoCo and report how it went."""
    if args.video is not None and not args.video.lower().endswith(".mp4"):
        raise UsageError(f"--video must name an .mp4 file, got {args.video!r}")
    if args.fps is not None and args.video is None:
        raise UsageError("--fps only applies with --video FILE.mp4")
    cell = cell_from(args)
    if cell.arm.dynamics is None:
        raise UsageError(
            f"--cell: cell '{cell.name}' has no [arm.dynamics] table; a "
            "simulation needs masses and motor torques"
        )
    order = parse_order(cell, args.flavors, where="FLAVOR arguments")
    people = people_from(args)
    # --kinematic-plan: plan as if the arm had no motors (conebot before torque checks)
    planning_cell = (
        replace(cell, arm=replace(cell.arm, dynamics=None)) if args.kinematic_plan else cell
    )
    plan = plan_order(order, planning_cell, law=args.law)
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"  # headless: EGL (Mesa renders without a GPU)
    from tqdm import tqdm

    from conebot.sim import simulate

    check_record(args)
    steps = int(plan.cycle_time_s * 1000) + 1
    with tqdm(total=steps, unit="step", disable=args.json or None, leave=False) as bar:
        res = simulate(plan, cell, args.control, people=people, progress=bar.update)
    payload = {
        "order": list(order),
        "cell": cell.name,
        "cycle_time_s": plan.cycle_time_s,
        **_result_json(res),
    }
    text = _text(res, plan.cycle_time_s)
    rec = open_recorder(
        args,
        cell,
        source="simulate",
        order=list(order),
        driver="mujoco",
        law=plan.law,
        control=args.control,
    )
    if rec is not None:
        from conebot.sim.record import record_simulation

        with rec:
            record_simulation(rec, res, plan, people)
        payload["recording"] = args.record
        text += f"\nrecorded {args.record} (at {cell.driver.rate_hz:g} Hz)"
    if args.video is not None:
        from conebot.sim.video import DEFAULT_FPS, RenderUnavailableError, render_video

        fps = DEFAULT_FPS if args.fps is None else args.fps
        frames = int(plan.cycle_time_s * fps) + 1
        with (
            tqdm(total=frames, unit="frame", disable=args.json or None, leave=False) as bar,
            flag("--video"),
        ):
            try:
                render_video(res, cell, args.video, fps=fps, progress=bar.update)
                payload["video_renderer"] = "mujoco"
            except RenderUnavailableError as exc:
                fallback_video(plan, res, cell, args.video, fps)
                payload["video_renderer"] = "conebot.viz"
                text += f"\n{exc}; drew the simulated motion with conebot's renderer instead"
        payload["video"] = args.video
        text += f"\nwrote {args.video}"
    emit(args, payload, text)
    return EXIT_OK if res.verdict == "served" else EXIT_UNMET


def register(sub: Any) -> None:
    """Add ``simulate`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "simulate",
        help="replay an order's plan in MuJoCo: tracking, torques, cone tilt, contacts",
        description=(
            "Plan an order, then replay it in MuJoCo at 1 ms: per joint a position servo, a "
            "velocity servo on the planned velocity and (control ff, the default) conebot's "
            "inverse-dynamics torque, the sum clipped at the motor's limit; the cone's mass "
            "grows as it is filled. Reports tracking error, peak torque against the limits, "
            "the cone's tilt, the TCP acceleration against the cell's bound, every contact, "
            "and a verdict: served, spilled, collided or motor saturated (exit 1 unless "
            "served). Needs MuJoCo (pip install 'conebot[sim]') and an [arm.dynamics] table."
        ),
        epilog=(
            "examples:\n  conebot simulate vanilla chocolate mango --cell compact\n"
            "  conebot simulate mango --cell compact --control pd --json\n"
            "  conebot simulate vanilla --cell compact --video cycle.mp4\n"
            "  conebot simulate vanilla --cell heavy.toml --kinematic-plan\n"
            "  conebot simulate vanilla --cell compact --sphere 0.3,-0.6,0.3:0.3,0.6,0.3:0.1:0:8\n"
            "  conebot simulate vanilla --cell compact --record sim.mcap   (at the control rate)"
        ),
    )
    p.add_argument("flavors", nargs="*", metavar="FLAVOR", help="1 to 3 flavors, bottom first")
    add_cell(p)
    add_law(p)
    add_json(p)
    p.add_argument(
        "--control",
        choices=CONTROLS,
        default="ff",
        help="ff: servos + inverse-dynamics feed-forward (default); pd: servos only",
    )
    p.add_argument(
        "--kinematic-plan",
        action="store_true",
        help="plan without the motor torque limits, to see what the motors then do",
    )
    add_people(p)
    p.add_argument(
        "--video",
        metavar="FILE.mp4",
        help="render the simulation offscreen (MuJoCo, EGL or OSMesa)",
    )
    p.add_argument(
        "--fps",
        type=bounded(float, 1, 120),
        default=None,
        help="video frames per second, 1..120 (default 20)",
    )
    add_record(p)
    p.set_defaults(func=cmd_simulate)
