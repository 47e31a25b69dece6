"""Cold start-up of the short commands (issue 25) against an older commit, interleaved.

Usage:  python benchmarks/bench_startup.py [--rev d85c521] [--rounds 5] [--only NAME ...]

Each command (``tests/cli/test_no_numba.py``'s list: ``--help``, ``order`` and ``serve`` of one
order on the default cell, ``fk``, ``jacobian``, ``singularity``, closed-form ``ik``,
``symbolic``, every ``export`` format) runs as ``python -m conebot …`` in a fresh interpreter,
once with this checkout's ``src`` and once with the older commit's, extracted by ``git archive``
into a temporary folder; the two alternate round by round so both see the same machine load.
One untimed run of each first writes the bytecode caches (each side its own,
``PYTHONPYCACHEPREFIX``, whatever ``PYTHONDONTWRITEBYTECODE`` says). Prints a Markdown table:
the median wall and CPU (user + system of the child) seconds over the rounds and after /
before (the issue's bound: ≤ 1.1×).
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.cli.test_no_numba import ORDER, SHORT  # noqa: E402  (one list of short commands)


def extract(rev: str) -> Path:
    """``rev``'s ``src`` in a temporary folder; returns that ``src``."""
    out = Path(tempfile.mkdtemp(prefix="conebot_startup_"))
    tar = subprocess.run(
        ["git", "-C", str(ROOT), "archive", rev, "src"], check=True, capture_output=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(tar)) as t:
        t.extractall(out, filter="data")
    return out / "src"


class CommandError(Exception):
    """The command exits with an error (the older commit may not have it)."""


def once(src: Path, argv: list[str], cwd: Path) -> tuple[float, float]:
    """Wall and CPU seconds of ``python -m conebot argv`` with ``src`` first on the path, in
    a new folder under cwd holding ``one.txt`` (the order ``serve`` reads).

    Raises:
        CommandError: When the command exits non-zero.
    """
    # each side its own bytecode cache, written by the untimed run (PYTHONDONTWRITEBYTECODE
    # in the caller's environment would leave one side compiling its sources every run)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env |= {"PYTHONPATH": str(src), "PYTHONPYCACHEPREFIX": str(src.parent / "pycache")}
    cwd = Path(tempfile.mkdtemp(dir=cwd))  # a fresh folder: export moveit and bag want one
    (cwd / "one.txt").write_text(" ".join(ORDER) + "\n", encoding="utf-8")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-m", "conebot", *argv], cwd=cwd, env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise CommandError(f"exited {out.returncode}: {out.stderr.strip()[-200:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--rev", default="d85c521", help="the older commit (default: d85c521)")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default: 5)")
    ap.add_argument("--only", nargs="+", choices=sorted(SHORT), help="only these commands")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="conebot_startup_work_"))
    here = work / "after" / "src"  # a link to this checkout's src: its cache beside it
    here.parent.mkdir()
    here.symlink_to(ROOT / "src")
    sources = {"before": extract(args.rev), "after": here}
    try:
        table(args.rev, args.rounds, args.only or list(SHORT), sources, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
        shutil.rmtree(sources["before"].parent, ignore_errors=True)
    return 0


def table(rev: str, rounds: int, names: list[str], sources: dict[str, Path], work: Path) -> None:
    """Print the Markdown table of the commands ``names`` (see the module docstring)."""
    print(
        f"| command (cold start, {rounds} rounds) | before wall | after wall | after/before "
        "| before CPU | after CPU | after/before |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in names:
        argv = SHORT[name]
        here = dict(sources)
        for k, src in sources.items():  # untimed: bytecode caches
            try:
                once(src, argv, work)
            except CommandError as exc:
                if k == "after":
                    raise SystemExit(f"conebot {' '.join(argv)}: {exc}") from None
                del here[k]
        s: dict[str, list[tuple[float, float]]] = {k: [] for k in here}
        for _ in range(rounds):
            for k, src in here.items():
                s[k].append(once(src, argv, work))
        med = {k: [statistics.median(x[i] for x in v) for i in (0, 1)] for k, v in s.items()}
        aw, ac = med["after"]
        if "before" not in med:
            print(
                f"| `conebot {' '.join(argv)}` | not in {rev} | {aw:.3f} s | | | {ac:.3f} s | |",
                flush=True,
            )
            continue
        bw, bc = med["before"]
        print(
            f"| `conebot {' '.join(argv)}` | {bw:.3f} s | {aw:.3f} s | {aw / bw:.2f}× "
            f"| {bc:.3f} s | {ac:.3f} s | {ac / bc:.2f}× |",
            flush=True,
        )


if __name__ == "__main__":
    raise SystemExit(main())
