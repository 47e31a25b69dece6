"""What both ``conebot sweep`` commands share: the runner their flags pick (local processes,
this process or a Dask cluster), the orders to sweep, the output folder and the progress bar."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from conebot.cli.args import UsageError
from conebot.planning import Cell, all_orders, parse_order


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


def _out_dir(text: str) -> Path:
    p = Path(text)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {text}: cannot create ({exc.strerror or exc})") from None
    return p
