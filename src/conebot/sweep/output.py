"""What a sweep leaves behind: per-scenario rows, track files to replay, a one-screen summary.

Rows are written as CSV (and also as Parquet when pyarrow happens to be installed; conebot
does not depend on it). Every file is written atomically (:func:`conebot._files.atomic_path`).
"""

from __future__ import annotations

import csv
import importlib.util
import math
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

from conebot._files import atomic_path
from conebot.sweep.crowd import Person
from conebot.sweep.scenario import ScenarioResult


def _cell(v: Any) -> Any:
    return repr(v) if isinstance(v, float) else v


def scenario_columns() -> list[str]:
    """The header of a sweep's ``scenarios.csv``: the keys of :meth:`ScenarioResult.row`."""
    return [f.name for f in fields(ScenarioResult) if f.name != "stop_points"] + ["violation"]


def write_rows(
    path: str | Path, rows: Sequence[dict[str, Any]], columns: Sequence[str] | None = None
) -> list[Path]:
    """Write rows (dicts with the same keys) as CSV, plus ``.parquet`` beside it when pyarrow
    is installed; floats with ``repr`` (round-trip exact). Returns the files written.

    ``columns`` names the header when there may be no rows (an interrupted sweep's file then
    holds the header alone); by default the first row's keys."""
    p = Path(path)
    keys = list(columns) if columns is not None else list(rows[0]) if rows else []
    with atomic_path(p) as tmp, tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(keys)
        for r in rows:
            w.writerow([_cell(r[k]) for k in keys])
    out = [p]
    if rows and importlib.util.find_spec("pyarrow") is not None:
        import pyarrow as pa  # type: ignore[import-not-found,unused-ignore]
        import pyarrow.parquet as pq  # type: ignore[import-not-found,unused-ignore]

        pq_path = p.with_suffix(".parquet")
        table = pa.Table.from_pylist([dict(r) for r in rows])
        with atomic_path(pq_path) as tmp:
            pq.write_table(table, tmp)
        out.append(pq_path)
    return out


def write_tracks(
    folder: str | Path, index: int, people: Sequence[Person]
) -> list[tuple[Path, Path, float]]:
    """Each person's measured track (what the monitor was given) and true track as CSV
    ``t, x, y, z`` (exact to the bit), named ``scenario<i>_<person>_measured.csv`` and
    ``…_true.csv``. Returns (measured file, true file, measured radius [m]) per person."""
    base = Path(folder)
    out = []
    for p in people:
        files = []
        for kind, s in (("measured", p.measured), ("true", p.true)):
            f = base / f"scenario{index}_{p.true.name}_{kind}.csv"
            with atomic_path(f) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(["t", "x", "y", "z"])
                for t, xyz in zip(s.times.tolist(), s.points.tolist(), strict=True):
                    w.writerow([repr(t), *(repr(v) for v in xyz)])
            files.append(f)
        out.append((files[0], files[1], p.measured.radius))
    return out


def _m(v: float | None, unit: str = "m", prec: int = 3) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:.{prec}f} {unit}"


def summary_text(
    summary: dict[str, Any],
    cell: str,
    orders: Sequence[str],
    people: int,
    runner: str,
    elapsed_s: float,
) -> str:
    """The sweep's one-screen text summary."""
    n = summary.get("scenarios", 0)
    if not n:
        return f"safety sweep on cell {cell}: no scenario finished"
    d, s = summary["delay_s"], summary["stops_per_cycle"]
    shown = ", ".join(orders[:3]) + (f", … ({len(orders)} orders)" if len(orders) > 3 else "")
    viol, blocked = summary["violations"], summary["blocked"]
    lines = [
        f"safety sweep: cell {cell}, {n} scenarios × {people} people, orders: {shown}",
        f"  ran on {runner} in {elapsed_s:.1f} s ({n / max(elapsed_s, 1e-9):.2f} scenarios/s)",
        f"  delay [s]        p50 {d['p50']:.3f}  p90 {d['p90']:.3f}  p99 {d['p99']:.3f}  "
        f"max {d['max']:.3f}  mean {d['mean']:.3f}",
        f"  stops per cycle  median {s['p50']:g}  mean {s['mean']:.2f}  max {s['max']}  "
        f"cycles with a stop {100 * s['cycles_with_a_stop']:.1f} %  held "
        f"{summary['stopped_s_per_cycle']:.2f} s/cycle",
        f"  margin (separation − S_p while moving): min {_m(summary['min_margin_m'], prec=4)}, "
        f"1st percentile {_m(summary['margin_m_p1'], prec=4)}",
        f"  throughput       {summary['orders_per_hour_without_people']:.1f} orders/hour "
        f"without people, {summary['orders_per_hour_with_people']:.1f} with people",
        f"  contacts while moving: {summary['contacts_moving']};  scenarios where someone "
        f"touched a standing arm: {summary['scenarios_touching_a_standing_arm']}",
        f"  blocked cycles (longer than ssm.max_wait_s): {len(blocked)}"
        + (f" (scenarios {', '.join(map(str, blocked[:10]))})" if blocked else ""),
        ("  VIOLATIONS: " + ", ".join(f"scenario {i}" for i in viol[:10]))
        if viol
        else "  no violation: separation ≥ S_p whenever the arm moved, no contact while moving",
    ]
    return "\n".join(lines)


def interruption_text(
    interrupted: bool, done: int, requested: int, planned: int, orders: int
) -> str | None:
    """``interrupted after N of M scenarios`` (saying so when it stopped while planning the
    orders), or None for a sweep that ran to the end.

    Example:
        >>> interruption_text(True, 0, 400, 5, 39)
        'interrupted after 0 of 400 scenarios (while planning: 5 of 39 orders planned)'
    """
    if not interrupted:
        return None
    where = f" (while planning: {planned} of {orders} orders planned)" if planned < orders else ""
    return f"interrupted after {done} of {requested} scenarios{where}"


def stop_points(results: Sequence[ScenarioResult]) -> list[list[float]]:
    """Every stop's cone position [m] over the sweep, for the JSON summary."""
    return [list(p) for r in results for p in r.stop_points]
