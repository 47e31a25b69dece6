"""Crash soak: SIGKILL ``conebot shop`` at random moments over many cycles (default 100) and
check that every acknowledged order is present exactly once and interrupted ones are marked.

Usage:  python benchmarks/soak_shop_crash.py [--cycles 100] [--seed 0]

The same cycle as tests/shop/test_crash.py (which runs 20), longer.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

from tests.shop.crashing import check, run_cycles


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--cycles", type=int, default=100, help="kill cycles (100)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (0)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        db = Path(d) / "soak.sqlite"
        t0 = time.monotonic()
        log = run_cycles(db, args.cycles, seed=args.seed)
        counts = check(db, log)
    print(
        f"{log.cycles} SIGKILL cycles in {time.monotonic() - t0:.0f} s: "
        f"{len(log.acked)} acknowledged orders, each stored once; by status {counts}; "
        f"{len(log.preparing_at_kill)} killed while being prepared, all marked interrupted"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
