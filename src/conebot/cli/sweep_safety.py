"""``conebot sweep safety``: the Monte-Carlo SSM certification, its files, and the commands
that replay a scenario (the sweep's ``--replay``, and ``conebot order … --ssm --track``)."""

from __future__ import annotations

import argparse
import shlex
import time
from pathlib import Path
from typing import Any

from conebot.cli.args import EXIT_INTERRUPTED, EXIT_OK, EXIT_UNMET, UsageError, flag
from conebot.cli.output import dumps, emit
from conebot.cli.pictures import _viz
from conebot.cli.sweep_runs import _bar, _check_runner_flags, _orders, _out_dir, _runner
from conebot.planning import Cell, Plan, plan_order

MAX_SCENARIOS = 10_000_000
MAX_PEOPLE = 100
MAX_STOP_POINTS = 100_000
"""Stop positions kept in summary.json (the first ones; the plot shows them all)."""


def _plans(cell: Cell, orders: list[tuple[str, ...]], runner: Any) -> list[Plan]:
    from conebot.sweep.safety import plan_orders

    bar = _bar(len(orders), "planning")
    try:
        return plan_orders(cell, orders, runner, bar.update)
    finally:
        bar.close()


def _orders_words(args: argparse.Namespace) -> list[str]:
    words: list[str] = []
    for o in args.orders or [["all"]]:
        words += ["--orders", *o]
    return words


def replay_commands(
    args: argparse.Namespace, index: int, order: str, tracks: list[tuple[Path, Path, float]]
) -> list[str]:
    """The commands that replay scenario ``index``: the sweep itself, and with one person
    ``conebot order … --ssm --track`` on the saved measured track (what the monitor saw)."""
    sweep = [
        "conebot",
        "sweep",
        "safety",
        "--cell",
        args.cell,
        *_orders_words(args),
        "--people",
        str(args.people),
        "--seed",
        str(args.seed),
        "--replay",
        str(index),
    ]
    out = [shlex.join(sweep)]
    if tracks:
        measured, _, radius = tracks[0]
        cmd = [
            "conebot",
            "order",
            *order.split(),
            "--cell",
            args.cell,
            "--ssm",
            "--track",
            str(measured),
            "--radius",
            repr(radius),
        ]
        note = "" if len(tracks) == 1 else f"   # person 1 of {len(tracks)}: --track takes one"
        out.append(shlex.join(cmd) + note)
    return out


def cmd_safety(args: argparse.Namespace) -> int:
    """``conebot sweep safety``: exit 0 clean, 1 on a violation, 130 interrupted."""
    from conebot.sweep import Interrupted, SafetySweep, run_scenario, safety_sweep, scenario_seeds
    from conebot.sweep.output import (
        interruption_text,
        scenario_columns,
        stop_points,
        summary_text,
        write_rows,
        write_tracks,
    )
    from conebot.sweep.safety import summarize

    if args.scenarios <= 0:
        raise UsageError(f"--scenarios {args.scenarios}: allowed: 1..{MAX_SCENARIOS}")
    if args.people < 0:
        raise UsageError(f"--people {args.people}: allowed: 0..{MAX_PEOPLE}")
    _check_runner_flags(args)
    from conebot.cli.args import cell_from

    cell = cell_from(args)
    orders = _orders(args, cell)
    if args.replay is not None:
        return _replay(args, cell, orders, _out_dir(args.out))
    runner = _runner(args)
    plans: list[Plan] = []
    sweep, bar, planned, out = None, None, 0, None
    t0 = time.perf_counter()
    interrupted = False
    try:  # Ctrl-C once the folder exists: keep what finished, write it, exit 130
        out = _out_dir(args.out)
        plans = _plans(cell, orders, runner)
        planned = len(plans)
        bar = _bar(args.scenarios, "scenarios")
        t0 = time.perf_counter()
        sweep = safety_sweep(
            cell, plans, args.scenarios, args.people, args.seed, runner, on_done=bar.update
        )
    except Interrupted as exc:  # while planning it carries the plans made, and no sweep
        sweep, interrupted = exc.result, True
        planned = planned or sum(p is not None for p in exc.partial)
    except KeyboardInterrupt:  # between the sweep's own checks: nothing known finished
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        runner.shutdown()
    if out is None:  # Ctrl-C before the folder existed: nowhere to write, nothing done
        raise KeyboardInterrupt
    elapsed = time.perf_counter() - t0
    done = sweep.done if isinstance(sweep, SafetySweep) else []
    files = write_rows(out / "scenarios.csv", [r.row() for r in done], scenario_columns())
    summary = summarize(done)
    violations = []
    for i in summary.get("violations", [])[:10]:
        res, people, _ = run_scenario(
            cell, plans[i % len(plans)], scenario_seeds(args.seed, i + 1)[i], args.people, i
        )
        tracks = write_tracks(out, i, people)
        violations.append(
            {
                "scenario": i,
                "seed": args.seed,
                "spawn_key": [i],
                "min_margin_m": res.min_margin_m,
                "contacts_moving": res.contacts_moving,
                "tracks": [str(m) for m, _, _ in tracks],
                "replay": replay_commands(args, i, res.order, tracks),
            }
        )
    payload = {
        "cell": cell.name,
        "orders": [" ".join(o) for o in orders],
        "people": args.people,
        "seed": args.seed,
        "requested": args.scenarios,
        "interrupted": interrupted,
        "interruption": interruption_text(
            interrupted, len(done), args.scenarios, planned, len(orders)
        ),
        "runner": runner.name,
        "elapsed_s": elapsed,
        **summary,
        "violation_details": violations,
        "stop_points_m": stop_points(done)[:MAX_STOP_POINTS],
    }
    with flag("--out"):  # the data first: a Ctrl-C while drawing leaves them written
        from conebot._files import atomic_path

        with atomic_path(out / "summary.json") as tmp:
            tmp.write_text(dumps(payload) + "\n", encoding="utf-8")
    files.append(out / "summary.json")
    if done and not args.no_plots:
        _viz()
        from conebot.sweep.plots import safety_figures

        files += safety_figures(out, done, cell)
    text = summary_text(
        summary, cell.name, [" ".join(o) for o in orders], args.people, runner.name, elapsed
    )
    for v in violations:
        text += (
            f"\n  scenario {v['scenario']} (seed {args.seed}, spawn key [{v['scenario']}])"
            f": margin {v['min_margin_m']:.6f} m; replay:\n    " + "\n    ".join(v["replay"])
        )
    if interrupted:
        text += f"\n{payload['interruption']}"
    text += "\nwrote " + ", ".join(str(f) for f in files)
    payload.pop("stop_points_m")
    emit(args, payload, text)
    if interrupted:
        return EXIT_INTERRUPTED
    return EXIT_UNMET if summary.get("violations") else EXIT_OK


def _replay(args: argparse.Namespace, cell: Cell, orders: list[tuple[str, ...]], out: Path) -> int:
    from conebot.sweep import run_scenario, scenario_seeds
    from conebot.sweep.output import write_tracks

    i = args.replay
    plan = plan_order(orders[i % len(orders)], cell)
    res, people, safe = run_scenario(
        cell, plan, scenario_seeds(args.seed, i + 1)[i], args.people, i
    )
    tracks = write_tracks(out, i, people)
    payload = {
        **res.row(),
        "violation": res.violation,
        "events": [
            {
                "kind": e.kind,
                "t_s": e.t_s,
                "obstacle": e.obstacle,
                "separation_m": e.separation_m,
                "protective_distance_m": e.protective_distance_m,
            }
            for e in safe.events
        ],
        "tracks": [str(m) for m, _, _ in tracks],
        "replay": replay_commands(args, i, res.order, tracks),
    }
    lines = [
        f"scenario {i} (seed {args.seed}): order {res.order}, {args.people} people, "
        f"cycle {res.cycle_s:.3f} s (planned {res.planned_cycle_s:.3f}), "
        f"{res.stops} stop(s), margin {res.min_margin_m:.4f} m, "
        + ("VIOLATION" if res.violation else "no violation")
    ]
    lines += [f"  {e.t_s:8.3f} s  {e.kind:10s} {e.obstacle}" for e in safe.events]
    lines += [f"  track {m} (radius {r:.4f} m; true track {t})" for m, t, r in tracks]
    lines += ["  replay: " + c for c in payload["replay"]]
    emit(args, payload, "\n".join(lines))
    return EXIT_UNMET if res.violation else EXIT_OK
