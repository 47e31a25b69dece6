"""Issue 25's planning rows: an older commit against this checkout, in ONE process.

Usage:  python benchmarks/bench_plan_speed.py [--rev d85c521] [--quick] [--plot PNG]

Rows (CPU time, medians of interleaved rounds, ± half the range; ratios only mean something
within one run): plan_order + verify of a 3-flavor order on the three shipped cells; a
``conebot serve`` of 117 default-cell orders (every order three times, each cycle from the
last one's home) per order; a compact-cell layout search's candidates per CPU-second (seeded
candidates of ``sweep layout --cell compact``, every order planned for each, as
``evaluate_candidate`` does). Then where the time goes, per cell, before and after: routing
(via searches included), detours, the exact timing of the chosen moves, verification (with
the planner's look at the contacts first) and the rest; ``--plot`` draws it as stacked bars.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from before_after import ROOT, Bench, base_package, times

ORDER = ("vanilla", "chocolate", "mango")
PARTS = {
    "_best_route": "routing",
    "detour_leg": "detours",
    "_assemble": "timing the moves",
    "verify_plan": "verification",
    "clearance_contacts": "verification",
}


def mods(name: str) -> dict[str, Any]:
    return {
        m: importlib.import_module(f"{name}.{m}")
        for m in ("planning", "config", "planning.planner", "sweep.layout")
    }


def plan_rows(bench: Bench, new: dict[str, Any], old: dict[str, Any], quick: bool) -> list[str]:
    rows = []
    for cname, k in (("default", 20), ("compact", 3), ("counter", 1)):
        cell, cellb = new["config"].load_cell(cname), old["config"].load_cell(cname)
        r = bench.run(
            {
                "before": times(lambda c=cellb: old["planning"].plan_order(ORDER, c), k),
                "after": times(lambda c=cell: new["planning"].plan_order(ORDER, c), k),
            },
            3 if quick else None,
        )
        rows.append(bench.row(f"plan_order + verify, {cname}, 3 flavors, per plan", r))

    def serve(m: dict[str, Any], cell: Any) -> tuple[Callable[[], None], int]:
        orders = m["planning.planner"].all_orders(cell) * 3

        def run() -> None:
            q = cell.station("home").q
            for o in orders:
                q = m["planning"].plan_order(o, cell, home_q=q).arrivals[-1][1]

        return run, len(orders)

    cell, cellb = new["config"].load_cell("default"), old["config"].load_cell("default")
    r = bench.run({"before": serve(old, cellb), "after": serve(new, cell)}, 3 if quick else 5)
    rows.append(
        bench.row(
            f"serve of 117 default orders, per order; orders/s "
            f"{1 / r['before'][0]:.0f} → {1 / r['after'][0]:.0f}",
            r,
        )
    )

    def layout(m: dict[str, Any], n: int) -> tuple[Callable[[], None], int]:
        lay = m["sweep.layout"]  # the space is sweep/layout_space.py's since the split
        spaces = (
            getattr(lay, "layout_space", None)
            or importlib.import_module(f"{lay.__name__}_space").layout_space
        )
        space = spaces(m["config"].load_cell("compact"), lay.cell_document("compact"))
        rng = np.random.default_rng(25)
        xs = [space.start] + [
            space.lower + rng.random(len(space.lower)) * (space.upper - space.lower)
            for _ in range(n - 1)
        ]
        return (lambda: [lay.evaluate_candidate((space, x)) for x in xs]), len(xs)

    n = 3 if quick else 6
    r = bench.run({"before": layout(old, n), "after": layout(new, n)}, 2 if quick else 3)
    rows.append(
        bench.row(
            f"sweep layout --cell compact, per candidate ({n} seeded, every "
            f"order planned); candidates per CPU-second {1 / r['before'][0]:.2f} "
            f"→ {1 / r['after'][0]:.2f}",
            r,
        )
    )
    return rows


def breakdown(m: dict[str, Any], cname: str, rounds: int) -> dict[str, float]:
    """CPU seconds per plan in each part of plan_order (the planner's own names wrapped)."""
    planner = m["planning.planner"]
    spent: dict[str, float] = {}
    saved = {}
    for name, part in PARTS.items():
        if not hasattr(planner, name):
            continue
        f = saved[name] = getattr(planner, name)

        def wrapped(*a: Any, _f: Callable[..., Any] = f, _p: str = part, **k: Any) -> Any:
            t0 = time.process_time()
            try:
                return _f(*a, **k)
            finally:
                spent[_p] = spent.get(_p, 0.0) + time.process_time() - t0

        setattr(planner, name, functools.wraps(f)(wrapped))
    try:
        cell = m["config"].load_cell(cname)
        m["planning"].plan_order(ORDER, cell)
        spent.clear()
        t0 = time.process_time()
        for _ in range(rounds):
            m["planning"].plan_order(ORDER, cell)
        total = (time.process_time() - t0) / rounds
    finally:
        for name, f in saved.items():
            setattr(planner, name, f)
    out = {p: v / rounds for p, v in spent.items()}
    out["rest"] = max(total - sum(out.values()), 0.0)
    return out


def plot(parts: dict[str, dict[str, dict[str, float]]], path: str, rev: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["routing", "detours", "timing the moves", "verification", "rest"]
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8))
    for ax, (cname, by) in zip(axes, parts.items(), strict=True):
        bottom = np.zeros(2)
        for n in names:
            vals = np.array([by[w].get(n, 0.0) * 1e3 for w in ("before", "after")])
            ax.bar([f"{rev}", "now"], vals, bottom=bottom, label=n)
            bottom += vals
        ax.set_title(f"{cname}: plan_order, 3 flavors")
        ax.set_ylabel("CPU ms per plan")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--rev", default="d85c521", help="the older commit (default: d85c521)")
    ap.add_argument("--quick", action="store_true", help="fewer rounds")
    ap.add_argument("--plot", help="write the time breakdown as stacked bars to this PNG")
    args = ap.parse_args()
    sys.path[:0] = [str(base_package(args.rev)), str(ROOT / "src")]  # this checkout's conebot
    new, old = mods("conebot"), mods("conebot_base")
    bench = Bench(3 if args.quick else 5, time.process_time)
    print("| row | before | after | speed-up | |\n|---|---|---|---|---|")
    plan_rows(bench, new, old, args.quick)
    parts: dict[str, dict[str, dict[str, float]]] = {}
    print("\n| cell | part | before [ms] | after [ms] |\n|---|---|---|---|")
    for cname, k in (("default", 20), ("compact", 3), ("counter", 2)):
        parts[cname] = {"before": breakdown(old, cname, k), "after": breakdown(new, cname, k)}
        for p in ("routing", "detours", "timing the moves", "verification", "rest"):
            b, a = (parts[cname][w].get(p, 0.0) * 1e3 for w in ("before", "after"))
            print(f"| {cname} | {p} | {b:.1f} | {a:.1f} |")
    if args.plot:
        plot(parts, args.plot, args.rev)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
