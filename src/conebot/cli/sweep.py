"""``conebot sweep safety`` (Monte-Carlo SSM certification) and ``conebot sweep layout``."""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from conebot.cli.args import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_UNMET,
    UsageError,
    add_cell,
    add_json,
    bounded,
    flag,
)
from conebot.cli.output import dumps, emit
from conebot.cli.pictures import _viz
from conebot.planning import Cell, Plan, all_orders, parse_order, plan_order

MAX_SCENARIOS = 10_000_000
MAX_PEOPLE = 100
MAX_STOP_POINTS = 100_000
"""Stop positions kept in summary.json (the first ones; the plot shows them all)."""


def _bar(total: int, what: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=what, unit="", file=sys.stderr, disable=None)


def _check_runner_flags(args: argparse.Namespace) -> None:
    if args.dask is not None and args.workers is not None:
        raise UsageError("--dask and --workers exclude each other (Dask has its own workers)")


def _runner(args: argparse.Namespace) -> Any:
    from conebot.sweep import dask_executor, process_runner, serial_runner

    _check_runner_flags(args)
    if args.dask is not None:
        return dask_executor(args.dask, args.dask_timeout)
    if args.workers == 1:
        return serial_runner()
    return process_runner(args.workers)


def _orders(args: argparse.Namespace, cell: Cell) -> list[tuple[str, ...]]:
    given = args.orders or [["all"]]
    if any(len(o) == 1 and o[0].lower() == "all" for o in given):
        if len(given) > 1:
            raise UsageError("--orders all cannot be combined with other --orders")
        return all_orders(cell)
    return [parse_order(cell, o, where="--orders") for o in given]


def _plans(cell: Cell, orders: list[tuple[str, ...]], runner: Any) -> list[Plan]:
    from conebot.sweep.safety import plan_orders

    bar = _bar(len(orders), "planning")
    try:
        return plan_orders(cell, orders, runner, bar.update)
    finally:
        bar.close()


def _out_dir(text: str) -> Path:
    p = Path(text)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {text}: cannot create ({exc.strerror or exc})") from None
    return p


def _orders_words(args: argparse.Namespace) -> list[str]:
    words: list[str] = []
    for o in args.orders or [["all"]]:
        words += ["--orders", *o]
    return words


def replay_commands(args: argparse.Namespace, index: int, order: str,
                    tracks: list[tuple[Path, Path, float]]) -> list[str]:  # fmt: skip
    """The commands that replay scenario ``index``: the sweep itself, and with one person
    ``conebot order … --ssm --track`` on the saved measured track (what the monitor saw)."""
    sweep = ["conebot", "sweep", "safety", "--cell", args.cell, *_orders_words(args),
             "--people", str(args.people), "--seed", str(args.seed), "--replay", str(index)]
    out = [shlex.join(sweep)]
    if tracks:
        measured, _, radius = tracks[0]
        cmd = ["conebot", "order", *order.split(), "--cell", args.cell, "--ssm", "--track",
               str(measured), "--radius", repr(radius)]  # fmt: skip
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
        sweep = safety_sweep(cell, plans, args.scenarios, args.people, args.seed, runner,
                             on_done=bar.update)  # fmt: skip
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
        res, people, _ = run_scenario(cell, plans[i % len(plans)], scenario_seeds(args.seed,
                                      i + 1)[i], args.people, i)  # fmt: skip
        tracks = write_tracks(out, i, people)
        violations.append({"scenario": i, "seed": args.seed, "spawn_key": [i],
                           "min_margin_m": res.min_margin_m,
                           "contacts_moving": res.contacts_moving,
                           "tracks": [str(m) for m, _, _ in tracks],
                           "replay": replay_commands(args, i, res.order, tracks)})  # fmt: skip
    payload = {"cell": cell.name, "orders": [" ".join(o) for o in orders],
               "people": args.people, "seed": args.seed, "requested": args.scenarios,
               "interrupted": interrupted, "interruption": interruption_text(
               interrupted, len(done), args.scenarios, planned, len(orders)),
               "runner": runner.name, "elapsed_s": elapsed,
               **summary, "violation_details": violations,
               "stop_points_m": stop_points(done)[:MAX_STOP_POINTS]}  # fmt: skip
    with flag("--out"):  # the data first: a Ctrl-C while drawing leaves them written
        from conebot._files import atomic_path

        with atomic_path(out / "summary.json") as tmp:
            tmp.write_text(dumps(payload) + "\n", encoding="utf-8")
    files.append(out / "summary.json")
    if done and not args.no_plots:
        _viz()
        from conebot.sweep.plots import safety_figures

        files += safety_figures(out, done, cell)
    text = summary_text(summary, cell.name, [" ".join(o) for o in orders], args.people,
                        runner.name, elapsed)  # fmt: skip
    for v in violations:
        text += f"\n  scenario {v['scenario']} (seed {args.seed}, spawn key [{v['scenario']}])" \
                f": margin {v['min_margin_m']:.6f} m; replay:\n    " + "\n    ".join(v["replay"])
    if interrupted:
        text += f"\n{payload['interruption']}"
    text += "\nwrote " + ", ".join(str(f) for f in files)
    payload.pop("stop_points_m")
    emit(args, payload, text)
    if interrupted:
        return EXIT_INTERRUPTED
    return EXIT_UNMET if summary.get("violations") else EXIT_OK


def _replay(args: argparse.Namespace, cell: Cell, orders: list[tuple[str, ...]],
            out: Path) -> int:  # fmt: skip
    from conebot.sweep import run_scenario, scenario_seeds
    from conebot.sweep.output import write_tracks

    i = args.replay
    plan = plan_order(orders[i % len(orders)], cell)
    res, people, safe = run_scenario(cell, plan, scenario_seeds(args.seed, i + 1)[i],
                                     args.people, i)  # fmt: skip
    tracks = write_tracks(out, i, people)
    payload = {**res.row(), "violation": res.violation,
               "events": [{"kind": e.kind, "t_s": e.t_s, "obstacle": e.obstacle,
                           "separation_m": e.separation_m,
                           "protective_distance_m": e.protective_distance_m}
                          for e in safe.events],
               "tracks": [str(m) for m, _, _ in tracks],
               "replay": replay_commands(args, i, res.order, tracks)}  # fmt: skip
    lines = [f"scenario {i} (seed {args.seed}): order {res.order}, {args.people} people, "
             f"cycle {res.cycle_s:.3f} s (planned {res.planned_cycle_s:.3f}), "
             f"{res.stops} stop(s), margin {res.min_margin_m:.4f} m, "
             + ("VIOLATION" if res.violation else "no violation")]  # fmt: skip
    lines += [f"  {e.t_s:8.3f} s  {e.kind:10s} {e.obstacle}" for e in safe.events]
    lines += [f"  track {m} (radius {r:.4f} m; true track {t})" for m, t, r in tracks]
    lines += ["  replay: " + c for c in payload["replay"]]
    emit(args, payload, "\n".join(lines))
    return EXIT_UNMET if res.violation else EXIT_OK


def cmd_layout(args: argparse.Namespace) -> int:
    """``conebot sweep layout``: writes the best cell, its table and the convergence plot."""
    from conebot.cli.args import cell_from
    from conebot.config import load_cell
    from conebot.sweep.layout import (
        candidate_document,
        cell_document,
        dump_toml,
        layout_space,
        search_layout,
    )
    from conebot.sweep.output import write_rows

    if args.budget < 5:
        raise UsageError(f"--budget {args.budget}: allowed: ≥ 5 (differential evolution's "
                         "smallest population)")  # fmt: skip
    _check_runner_flags(args)
    cell = cell_from(args)
    with flag("--cell"):
        doc = cell_document(args.cell)
    orders = _orders(args, cell)
    with flag("--span"):
        space = layout_space(cell, doc, args.vary, span_m=args.span, orders=orders,
                             nozzle_spacing_m=args.spacing)  # fmt: skip
    out = _out_dir(args.out)
    runner = _runner(args)
    bar = _bar(args.budget, "candidates")
    t0 = time.perf_counter()
    try:
        result = search_layout(space, args.budget, args.seed, runner, on_done=bar.update)
    finally:
        bar.close()
        runner.shutdown()
    elapsed = time.perf_counter() - t0
    shipped = result.candidates[0] if result.candidates else None
    best = result.best
    best_path = out / "best_cell.toml"
    from conebot._files import atomic_path

    with flag("--out"), atomic_path(best_path) as tmp:
        tmp.write_text(dump_toml(candidate_document(space, best.x)), encoding="utf-8")
    with flag("--out"):  # the written file is an ordinary cell: load it and plan every order
        check = load_cell(str(best_path))
    worst = max(plan_order(o, check).cycle_time_s for o in orders)
    names = [f"{s}_{c}" for s in space.stations for c in "xyz"]
    names += ["a2_m", "a3_m", "a4_m"] if space.links else []
    rows = [{"rank": k + 1, "worst_cycle_s": c.worst_cycle_s, "worst_order": " ".join(
             c.worst_order), **dict(zip(names, c.x.tolist(), strict=True))}
            for k, c in enumerate(result.top(args.top))]  # fmt: skip
    files = write_rows(out / "candidates.csv", rows) if rows else []
    if not args.no_plots:
        _viz()
        from conebot.sweep.plots import plot_convergence
        from conebot.viz.render import save_figure

        hist = [c.worst_cycle_s for c in result.candidates]
        files.append(save_figure(plot_convergence(hist, shipped.worst_cycle_s if shipped and
                                                  shipped.feasible else None),
                                 out / "convergence.png"))  # fmt: skip
    files.append(best_path)
    payload = {"cell": cell.name, "vary": args.vary, "budget": args.budget, "seed": args.seed,
               "evaluated": len(result.candidates), "interrupted": result.interrupted,
               "feasible": sum(c.feasible for c in result.candidates),
               "shipped_worst_cycle_s": shipped.worst_cycle_s if shipped else None,
               "best_worst_cycle_s": best.worst_cycle_s, "best_worst_order": list(
               best.worst_order), "verified_worst_cycle_s": worst, "best_cell": str(best_path),
               "runner": runner.name, "elapsed_s": elapsed, "top": rows}  # fmt: skip
    lines = [f"layout search on cell {cell.name} ({args.vary}, {len(orders)} order(s)): "
             f"{len(result.candidates)} candidates, {payload['feasible']} feasible, on "
             f"{runner.name} in {elapsed:.1f} s" + (" (interrupted)" if result.interrupted
                                                   else ""),
             f"  shipped layout: worst cycle {payload['shipped_worst_cycle_s']:.3f} s;  best: "
             f"{best.worst_cycle_s:.3f} s ({' '.join(best.worst_order)})",
             f"  {best_path} loads and every order plans and verifies: worst {worst:.3f} s",
             f"  {'#':>3s} {'worst [s]':>10s}  worst order"]  # fmt: skip
    lines += [f"  {r['rank']:3d} {r['worst_cycle_s']:10.3f}  {r['worst_order']}" for r in rows]
    lines.append("wrote " + ", ".join(str(f) for f in files))
    emit(args, payload, "\n".join(lines))
    return EXIT_INTERRUPTED if result.interrupted else EXIT_OK


def _span(text: str) -> list[float]:
    parts = text.split(",")
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not DX,DY,DZ (three numbers)") from None
    if len(vals) != 3 or not all(0 <= v <= 1 for v in vals):
        raise argparse.ArgumentTypeError(f"{text!r}: allowed: DX,DY,DZ, each 0..1 m")
    return vals


def _wrap(text: str) -> str:
    import textwrap

    return textwrap.fill(text, 90)


def _common(p: argparse.ArgumentParser) -> None:
    add_cell(p)
    p.add_argument("--orders", nargs="+", action="append", metavar="FLAVOR",
                   help="'all' (default: every order of the menu) or one order's flavors; "
                   "repeat --orders for several orders")  # fmt: skip
    p.add_argument("--seed", type=bounded(int, 0, 2**63 - 1), default=0,
                   help="root seed (scenario/candidate streams from SeedSequence(seed))")
    p.add_argument("--out", default="conebot-sweep", metavar="DIR",
                   help="folder for the results (created; default conebot-sweep)")
    p.add_argument("--workers", type=bounded(int, 1, 4096), default=None,
                   help="local processes (default: all cores; 1 runs in this process)")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run on a Dask cluster: tcp://HOST:PORT, or 'local' to start one")
    p.add_argument("--dask-timeout", type=bounded(float, 0.1, 600, " s"), default=10.0,
                   help="seconds to wait for the Dask scheduler (default 10)")
    p.add_argument("--no-plots", action="store_true", help="skip the pictures")
    add_json(p)


def register(sub: Any) -> None:
    """Add ``sweep safety`` and ``sweep layout`` to the subparsers ``sub``."""
    from conebot.cli.args import Parser

    p = sub.add_parser("sweep", help="sweeps at scale: safety Monte-Carlo, layout search",
                       description=_wrap("Run many plans or SSM simulations, locally (a "
                       "process pool on all cores) or on a Dask cluster (--dask), with "
                       "identical results either way."),
                       epilog="examples:\n  conebot sweep safety --cell compact --people 4 "
                       "--scenarios 2000\n  conebot sweep layout --cell compact --budget 100 "
                       "--dask local")  # fmt: skip
    kinds = p.add_subparsers(dest="sweep", metavar="KIND", parser_class=Parser)
    kinds.required = True
    s = kinds.add_parser(
        "safety", help="Monte-Carlo speed-and-separation certification with seeded people",
        description=_wrap("Draw N scenarios of K people (ISO 13855 walking at up to 1.6 m/s, "
        "approaching at up to 2.0 m/s near the arm, pausing at a station, leaving; seen by a "
        "sensor with latency and noise), run the SSM monitor over each order's cycle and "
        "check the true separation against S_p whenever the arm moves. Exit 1 if any "
        "scenario violates it (each reported with its seed and a replay command)."),
        epilog="examples:\n  conebot sweep safety --cell compact --orders vanilla chocolate "
        "mango --scenarios 2000 --people 4\n  conebot sweep safety --scenarios 100000 --dask "
        "tcp://10.0.0.5:8786 --out big\n  conebot sweep safety --cell compact --people 4 "
        "--seed 3 --replay 17")  # fmt: skip
    _common(s)
    s.add_argument("--scenarios", type=int, default=1000, metavar="N",
                   help="number of scenarios (default 1000)")
    s.add_argument("--people", type=int, default=2, metavar="K",
                   help="people per scenario (default 2)")
    s.add_argument("--replay", type=bounded(int, 0, MAX_SCENARIOS), default=None, metavar="I",
                   help="run scenario I alone, print its events and save its tracks")
    s.set_defaults(func=cmd_safety)
    lay = kinds.add_parser(
        "layout", help="search station positions (and link lengths) for the fastest cell",
        description=_wrap("Differential evolution (scipy) over station positions within a box "
        "about each shipped station (--span) and optionally the link lengths (±20 %), "
        "minimising the worst cycle time over the orders; every candidate is loaded and "
        "every order planned and verified. Writes the best cell as TOML."),
        epilog="examples:\n  conebot sweep layout --cell compact --budget 200\n"
        "  conebot sweep layout --cell compact --vary both --orders vanilla chocolate mango "
        "--budget 40 --out lay\n  conebot order vanilla --cell lay/best_cell.toml")  # fmt: skip
    _common(lay)
    lay.add_argument("--vary", choices=["stations", "links", "both"], default="stations")
    lay.add_argument("--budget", type=int, default=100, metavar="N",
                     help="candidates evaluated at most (default 100, ≥ 5)")
    lay.add_argument("--span", type=_span, default=[0.1, 0.1, 0.05], metavar="DX,DY,DZ",
                     help="half-widths of each station's box [m] (default 0.1,0.1,0.05)")
    lay.add_argument("--spacing", type=bounded(float, 0, 1, " m"), default=0.12,
                     help="smallest distance between two nozzles [m] (default 0.12)")
    lay.add_argument("--top", type=bounded(int, 1, 1000), default=10,
                     help="candidates in the table (default 10)")
    lay.set_defaults(func=cmd_layout)
