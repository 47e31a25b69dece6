"""``conebot serve``: orders back to back, one a line of a file or stdin, cycle after cycle.

Each cycle starts where the last ended; a line that is no order is reported with its line
number and skipped. :func:`split_flavors` is the rule that turns one line into flavors.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from conebot.cli.args import EXIT_OK, EXIT_UNMET, UsageError, add_cell, add_json, add_law, cell_from
from conebot.cli.output import emit, say
from conebot.errors import ConebotError
from conebot.planning import parse_order, plan_order


def split_flavors(line: str, menu: tuple[str, ...]) -> list[str]:
    """The flavors of one order line (the separator rule of ``conebot serve``).

    ``#`` starts a comment. With a comma on the line, flavors are separated by commas
    (``cookies and cream, mango``); without one, by whitespace, where a run of words that
    spells a menu name counts as one flavor, longest first (``cookies and cream mango``).
    Menu names contain neither ``,`` nor ``#`` (the cell loader refuses them).

    Example:
        >>> split_flavors("Cookies  and cream mango # for Ann", ("cookies and cream", "mango"))
        ['Cookies and cream', 'mango']
    """
    body = line.split("#", 1)[0]
    if "," in body:
        return [" ".join(item.split()) for item in body.split(",")]
    words = body.split()
    longest = max((len(m.split()) for m in menu), default=1)
    out, i = [], 0
    while i < len(words):
        for k in range(min(longest, len(words) - i), 0, -1):
            name = " ".join(words[i : i + k])
            if k == 1 or name.lower() in menu:
                out.append(name)
                i += k
                break
    return out


def read_orders(text: str, menu: tuple[str, ...]) -> list[tuple[int, list[str]]]:
    """(line number, flavors) of each order line; only a newline ends a line (a form feed,
    \\x85 or \\u2028 inside a line is whitespace, never a line break)."""
    out = []
    for n, line in enumerate(text.split("\n"), 1):
        flavors = split_flavors(line, menu)
        if any(flavors):
            out.append((n, flavors))
    return out


def _stdin_bytes() -> bytes:
    buffer = getattr(sys.stdin, "buffer", None)
    return buffer.read() if buffer is not None else sys.stdin.read().encode("utf-8")


def cmd_serve(args: argparse.Namespace) -> int:
    """``conebot serve [FILE|-]``: serve one order per line (a file or stdin), cycle after cycle."""
    from tqdm import tqdm

    cell = cell_from(args)
    source = "<stdin>" if args.file == "-" else args.file
    try:  # bytes from either, decoded alike (stdin's own encoding may not be UTF-8)
        raw = _stdin_bytes() if args.file == "-" else Path(args.file).read_bytes()
        text = raw.decode("utf-8")
    except OSError as exc:
        raise UsageError(f"{source}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise UsageError(f"{source}:{line}: not UTF-8 text (byte {raw[exc.start]:#04x})") from None
    served: list[dict[str, Any]] = []
    rejected: list[dict[str, Any]] = []
    t = 0.0
    q_end = cell.station("home").q
    jobs = read_orders(text, cell.menu)
    for n, words in tqdm(jobs, desc="serving", unit="order", file=sys.stderr, disable=None):
        where = f"{source}:{n}"
        try:
            order = parse_order(cell, words, where=where)
            plan = plan_order(order, cell, law=args.law, home_q=q_end)  # start where we are
        except ConebotError as exc:
            rejected.append({"line": n, "text": " ".join(words), "reason": str(exc)})
            say(f"conebot serve: {exc} — skipped", sys.stderr)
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
    payload = {
        "cell": cell.name,
        "served": served,
        "rejected": rejected,
        "total_time_s": t,
        "orders_per_hour": rate,
    }
    emit(args, payload, "\n".join(out))
    return EXIT_OK if not rejected else EXIT_UNMET


def register(sub: Any) -> None:
    """Add ``serve`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "serve",
        help="serve orders one after another from a file (one order per line)",
        description=(
            "Read one order per line (flavors separated by spaces or commas; # starts a "
            "comment) and serve them back to back, each cycle starting where the last ended. "
            "A bad line is reported with its line number and skipped; the others are served."
        ),
        epilog="examples:\n  printf 'vanilla\\nchocolate mango\\n' | conebot serve -\n"
        "  conebot serve orders.txt --cell compact --json",
    )
    p.add_argument("file", nargs="?", default="-", metavar="FILE", help="orders file, - for stdin")
    add_cell(p)
    add_law(p)
    add_json(p)
    p.set_defaults(func=cmd_serve)
