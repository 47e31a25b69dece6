"""``conebot sweep layout``: the layout search, and the best cell, its table and the
convergence plot it writes (the search itself: :mod:`conebot.sweep.layout`)."""

from __future__ import annotations

import argparse
import time

from conebot.cli.args import EXIT_INTERRUPTED, EXIT_OK, UsageError, flag
from conebot.cli.output import emit
from conebot.cli.pictures import _viz
from conebot.cli.sweep_runs import _bar, _check_runner_flags, _orders, _out_dir, _runner
from conebot.planning import plan_order


def cmd_layout(args: argparse.Namespace) -> int:
    """``conebot sweep layout``: writes the best cell, its table and the convergence plot."""
    from conebot.cli.args import cell_from
    from conebot.config import load_cell
    from conebot.sweep.layout import cell_document, dump_toml, search_layout
    from conebot.sweep.layout_space import candidate_document, layout_space
    from conebot.sweep.output import write_rows

    if args.budget < 5:
        raise UsageError(
            f"--budget {args.budget}: allowed: ≥ 5 (differential evolution's smallest population)"
        )
    _check_runner_flags(args)
    cell = cell_from(args)
    with flag("--cell"):
        doc = cell_document(args.cell)
    orders = _orders(args, cell)
    with flag("--span"):
        space = layout_space(
            cell, doc, args.vary, span_m=args.span, orders=orders, nozzle_spacing_m=args.spacing
        )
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
    rows = [
        {
            "rank": k + 1,
            "worst_cycle_s": c.worst_cycle_s,
            "worst_order": " ".join(c.worst_order),
            **dict(zip(names, c.x.tolist(), strict=True)),
        }
        for k, c in enumerate(result.top(args.top))
    ]
    files = write_rows(out / "candidates.csv", rows) if rows else []
    if not args.no_plots:
        _viz()
        from conebot.sweep.plots import plot_convergence
        from conebot.viz.render import save_figure

        hist = [c.worst_cycle_s for c in result.candidates]
        files.append(
            save_figure(
                plot_convergence(
                    hist, shipped.worst_cycle_s if shipped and shipped.feasible else None
                ),
                out / "convergence.png",
            )
        )
    files.append(best_path)
    payload = {
        "cell": cell.name,
        "vary": args.vary,
        "budget": args.budget,
        "seed": args.seed,
        "evaluated": len(result.candidates),
        "interrupted": result.interrupted,
        "feasible": sum(c.feasible for c in result.candidates),
        "shipped_worst_cycle_s": shipped.worst_cycle_s if shipped else None,
        "best_worst_cycle_s": best.worst_cycle_s,
        "best_worst_order": list(best.worst_order),
        "verified_worst_cycle_s": worst,
        "best_cell": str(best_path),
        "runner": runner.name,
        "elapsed_s": elapsed,
        "top": rows,
    }
    lines = [
        f"layout search on cell {cell.name} ({args.vary}, {len(orders)} order(s)): "
        f"{len(result.candidates)} candidates, {payload['feasible']} feasible, on "
        f"{runner.name} in {elapsed:.1f} s" + (" (interrupted)" if result.interrupted else ""),
        f"  shipped layout: worst cycle {payload['shipped_worst_cycle_s']:.3f} s;  best: "
        f"{best.worst_cycle_s:.3f} s ({' '.join(best.worst_order)})",
        f"  {best_path} loads and every order plans and verifies: worst {worst:.3f} s",
        f"  {'#':>3s} {'worst [s]':>10s}  worst order",
    ]
    lines += [f"  {r['rank']:3d} {r['worst_cycle_s']:10.3f}  {r['worst_order']}" for r in rows]
    lines.append("wrote " + ", ".join(str(f) for f in files))
    emit(args, payload, "\n".join(lines))
    return EXIT_INTERRUPTED if result.interrupted else EXIT_OK
