"""Served / refused / cell errors on seeded random cells, with and without the roadmap fallback.

Usage:  python benchmarks/bench_random_cells.py [--cells 200] [--mode both|before|after]
        [--json FILE]

The cells and orders are those of ``tests/planning/test_random_cells.py`` (its generator and
seed; one order per cell). ``before`` plans with the lattice fallback switched off (its
``Fallback`` replaced by one that refuses at once, as the planner did before it), ``after``
with it. Prints the counts per mode, the cells whose outcome changed, the refusals' reasons,
and the planning time per order (plan_order, verification included) overall and on the
orders the fallback served.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent.parent))

from conebot import ConfigError, InfeasibleError, load_cell, plan_order
from conebot.planning import planner, roadmap
from conebot.planning.legs import Leg
from tests.planning.test_random_cells import SEED, _random_cell


class _Off(roadmap.Fallback):
    """The planner without the fallback: every leg it is asked for keeps its refusal."""

    def __call__(self, qa: np.ndarray, qb: np.ndarray, why: str) -> Leg | str:
        self.calls += 1
        return why


class _Counting(roadmap.Fallback):
    """The fallback, counting the legs it served in a shared tally."""

    served_total = 0

    def __call__(self, qa: np.ndarray, qb: np.ndarray, why: str) -> Leg | str:
        out = super().__call__(qa, qb, why)
        _Counting.served_total += not isinstance(out, str)
        return out


def run(n_cells: int, fallback: bool) -> list[dict[str, object]]:
    """One row per cell: its outcome, order, reason and planning time."""
    planner.Fallback = _Counting if fallback else _Off  # type: ignore[misc]
    rng = np.random.default_rng(SEED)
    rows: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(n_cells):
            path = _random_cell(rng, Path(tmp), k)
            order = [
                str(f)
                for f in rng.choice(["vanilla", "chocolate", "mango"], int(rng.integers(1, 3)))
            ]
            row: dict[str, object] = {"cell": k, "order": " ".join(order)}
            try:
                cell = load_cell(path)
            except ConfigError as exc:
                rows.append({**row, "outcome": "cell error", "why": str(exc).split(": ", 1)[-1]})
                continue
            before = _Counting.served_total
            t0 = time.perf_counter()
            try:
                plan = plan_order(order, cell)
                row |= {"outcome": "served", "cycle_s": plan.cycle_time_s}
            except InfeasibleError as exc:
                row |= {"outcome": "refused", "why": str(exc)}
            row |= {"plan_s": time.perf_counter() - t0, "fallback": _Counting.served_total > before}
            rows.append(row)
            print(
                f"  {'after' if fallback else 'before'} cell {k}: {row['outcome']}",
                file=sys.stderr,
                flush=True,
            )
    return rows


def summary(name: str, rows: list[dict[str, object]]) -> str:
    """The counts and timings of one mode, as Markdown lines."""
    count = {o: sum(r["outcome"] == o for r in rows) for o in ("served", "refused", "cell error")}
    times = [float(str(r["plan_s"])) for r in rows if "plan_s" in r]
    fb = [float(str(r["plan_s"])) for r in rows if r.get("fallback")]
    lines = [
        f"| {name} | {len(rows)} | {count['served']} | {count['refused']} | "
        f"{count['cell error']} | {_ms(times)} | {_ms(fb)} ({len(fb)}) |"
    ]
    return "\n".join(lines)


def _ms(xs: list[float]) -> str:
    if not xs:
        return "–"
    return f"median {statistics.median(xs):.2f} s, max {max(xs):.2f} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=200)
    ap.add_argument("--mode", choices=("both", "before", "after"), default="both")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    modes = ["before", "after"] if args.mode == "both" else [args.mode]
    results = {m: run(args.cells, m == "after") for m in modes}
    print(
        "| mode | cells | served | refused | cell errors | plan time per order | "
        "with the fallback serving a leg (orders) |\n|---|---|---|---|---|---|---|"
    )
    for m in modes:
        print(summary(m, results[m]))
    for m in modes:
        print(f"\n{m}: refused")
        for r in results[m]:
            if r["outcome"] == "refused":
                print(f"- cell {r['cell']} {r['order']}: {r['why']}")
    if len(modes) == 2:
        print("\nchanged outcomes")
        for a, b in zip(results["before"], results["after"], strict=True):
            if a["outcome"] != b["outcome"]:
                print(f"- cell {a['cell']}: {a['outcome']} → {b['outcome']}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
