"""``conebot sweep``: the parser of its two commands, ``sweep safety`` (Monte-Carlo SSM
certification, :mod:`~conebot.cli.sweep_safety`) and ``sweep layout`` (the layout search,
:mod:`~conebot.cli.sweep_layout`); what both share is :mod:`~conebot.cli.sweep_runs`."""

from __future__ import annotations

import argparse
from typing import Any

from conebot.cli.args import add_cell, add_json, bounded
from conebot.cli.sweep_layout import cmd_layout
from conebot.cli.sweep_safety import MAX_SCENARIOS, cmd_safety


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
    p.add_argument(
        "--orders",
        nargs="+",
        action="append",
        metavar="FLAVOR",
        help="'all' (default: every order of the menu) or one order's flavors; "
        "repeat --orders for several orders",
    )
    p.add_argument(
        "--seed",
        type=bounded(int, 0, 2**63 - 1),
        default=0,
        help="root seed (scenario/candidate streams from SeedSequence(seed))",
    )
    p.add_argument(
        "--out",
        default="conebot-sweep",
        metavar="DIR",
        help="folder for the results (created; default conebot-sweep)",
    )
    p.add_argument(
        "--workers",
        type=bounded(int, 1, 4096),
        default=None,
        help="local processes (default: all cores; 1 runs in this process)",
    )
    p.add_argument(
        "--dask",
        metavar="ADDRESS",
        default=None,
        help="run on a Dask cluster: tcp://HOST:PORT, or 'local' to start one",
    )
    p.add_argument(
        "--dask-timeout",
        type=bounded(float, 0.1, 600, " s"),
        default=10.0,
        help="seconds to wait for the Dask scheduler (default 10)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the pictures")
    add_json(p)


def register(sub: Any) -> None:
    """Add ``sweep safety`` and ``sweep layout`` to the subparsers ``sub``."""
    from conebot.cli.args import Parser

    p = sub.add_parser(
        "sweep",
        help="sweeps at scale: safety Monte-Carlo, layout search",
        description=_wrap(
            "Run many plans or SSM simulations, locally (a "
            "process pool on all cores) or on a Dask cluster (--dask), with "
            "identical results either way."
        ),
        epilog="examples:\n  conebot sweep safety --cell compact --people 4 "
        "--scenarios 2000\n  conebot sweep layout --cell compact --budget 100 "
        "--dask local",
    )
    kinds = p.add_subparsers(dest="sweep", metavar="KIND", parser_class=Parser)
    kinds.required = True
    s = kinds.add_parser(
        "safety",
        help="Monte-Carlo speed-and-separation certification with seeded people",
        description=_wrap(
            "Draw N scenarios of K people (ISO 13855 walking at up to 1.6 m/s, "
            "approaching at up to 2.0 m/s near the arm, pausing at a station, leaving; seen by a "
            "sensor with latency and noise), run the SSM monitor over each order's cycle and "
            "check the true separation against S_p whenever the arm moves. Exit 1 if any "
            "scenario violates it (each reported with its seed and a replay command)."
        ),
        epilog="examples:\n  conebot sweep safety --cell compact --orders vanilla chocolate "
        "mango --scenarios 2000 --people 4\n  conebot sweep safety --scenarios 100000 --dask "
        "tcp://10.0.0.5:8786 --out big\n  conebot sweep safety --cell compact --people 4 "
        "--seed 3 --replay 17",
    )
    _common(s)
    s.add_argument(
        "--scenarios",
        type=int,
        default=1000,
        metavar="N",
        help="number of scenarios (default 1000)",
    )
    s.add_argument(
        "--people", type=int, default=2, metavar="K", help="people per scenario (default 2)"
    )
    s.add_argument(
        "--replay",
        type=bounded(int, 0, MAX_SCENARIOS),
        default=None,
        metavar="I",
        help="run scenario I alone, print its events and save its tracks",
    )
    s.set_defaults(func=cmd_safety)
    lay = kinds.add_parser(
        "layout",
        help="search station positions (and link lengths) for the fastest cell",
        description=_wrap(
            "Differential evolution (scipy) over station positions within a box "
            "about each shipped station (--span) and optionally the link lengths (±20 %), "
            "minimising the worst cycle time over the orders; every candidate is loaded and "
            "every order planned and verified. Writes the best cell as TOML."
        ),
        epilog="examples:\n  conebot sweep layout --cell compact --budget 200\n"
        "  conebot sweep layout --cell compact --vary both --orders vanilla chocolate mango "
        "--budget 40 --out lay\n  conebot order vanilla --cell lay/best_cell.toml",
    )
    _common(lay)
    lay.add_argument("--vary", choices=["stations", "links", "both"], default="stations")
    lay.add_argument(
        "--budget",
        type=int,
        default=100,
        metavar="N",
        help="candidates evaluated at most (default 100, ≥ 5)",
    )
    lay.add_argument(
        "--span",
        type=_span,
        default=[0.1, 0.1, 0.05],
        metavar="DX,DY,DZ",
        help="half-widths of each station's box [m] (default 0.1,0.1,0.05)",
    )
    lay.add_argument(
        "--spacing",
        type=bounded(float, 0, 1, " m"),
        default=0.12,
        help="smallest distance between two nozzles [m] (default 0.12)",
    )
    lay.add_argument(
        "--top", type=bounded(int, 1, 1000), default=10, help="candidates in the table (default 10)"
    )
    lay.set_defaults(func=cmd_layout)
