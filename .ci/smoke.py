"""Smoke test of an installed conebot, run away from the source tree (CI's wheel step).

Checks that the package imported is the installed one, that the shipped data files and the
typing marker came with it, and that the main job, the command line and ``--json`` work.
"""

from __future__ import annotations

import importlib.resources
import json
import subprocess
import sys
from pathlib import Path

import conebot


def main() -> int:
    """Run the checks; raise on the first failure, print a summary line and return 0."""
    where = Path(conebot.__file__).resolve()
    if "site-packages" not in where.parts:
        raise SystemExit(f"smoke: conebot imported from {where}, not from an installed wheel")
    files = importlib.resources.files("conebot")
    for name in ("py.typed", "data/default.toml", "data/compact.toml"):
        if not files.joinpath(name).is_file():
            raise SystemExit(f"smoke: the installed package lacks {name}")
    for name in ("default", "compact"):
        cell = conebot.load_cell(name)
        plan = conebot.plan_order([cell.menu[0]], cell)
        if plan.verification is None or not plan.verification.ok:
            raise SystemExit(f"smoke: the {name} cell's first flavor did not verify")
    T = conebot.fk(conebot.seed_arm(), [0, 0, 0, 0])
    if abs(T[0, 3] - 2**0.5) > 1e-12:
        raise SystemExit(f"smoke: fk at home puts the tool at x = {T[0, 3]}, not √2 m")

    def cli(*args: str) -> str:
        res = subprocess.run(
            [sys.executable, "-m", "conebot", *args],
            capture_output=True,
            text=True,
            check=False,
            timeout=120,
        )
        if res.returncode != 0:
            raise SystemExit(
                f"smoke: python -m conebot {' '.join(args)}: exit "
                f"{res.returncode}: {res.stderr.strip()}"
            )
        return res.stdout

    if cli("--version").strip() != f"conebot {conebot.__version__}":
        raise SystemExit("smoke: --version does not print the package's version")
    order = json.loads(cli("order", "vanilla", "chocolate", "--json"))
    if order["feasible"] is not True or order["order"] != ["vanilla", "chocolate"]:
        raise SystemExit(f"smoke: order --json is not a feasible vanilla, chocolate: {order}")
    print(
        f"smoke: conebot {conebot.__version__} from {where.parent}: shipped cells load and "
        f"verify; fk, --version, order --json ({order['cycle_time_s']:.3f} s) ok"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
