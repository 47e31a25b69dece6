"""Cell-layout search: where the stations go (and how long the links are) for the fastest
worst-case order.

The variables are the cone, customer and flavor stations' TCP positions in boxes about the
shipped ones, and with ``vary`` the lengths a2, a3, a4 (the space:
:mod:`conebot.sweep.layout_space`). Each candidate is a real cell document, loaded by
:func:`conebot.config.cell_from_mapping` and every order planned and verified by
:func:`conebot.plan_order`; the objective is the worst cycle time, :data:`PENALTY_S` (plus the
spacing deficit) for an infeasible candidate. The optimiser is scipy's differential evolution
with ``updating="deferred"`` and a seeded generator, through any executor: the search is
bit-identical serially, in a pool and on Dask, and never worse than the shipped layout.

Why this optimiser, and the rules in full: ``docs/internals.md``, "The layout search".
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConebotError, InputError
from conebot.planning.planner import plan_order
from conebot.sweep.execution import Interrupted, Runner, collect, run_tasks
from conebot.sweep.layout_space import LayoutSpace, candidate_document

PENALTY_S = 1e4
"""Score of an infeasible candidate [s] (far above any cycle a cell allows)."""
MIN_POPULATION = 5


@dataclass(frozen=True, slots=True)
class Candidate:
    """One evaluated layout.

    Attributes:
        x: Its decision vector (D,) [m].
        worst_cycle_s: Worst cycle over the orders [s], inf when infeasible.
        worst_order: That order, or ().
        reason: Why it is infeasible, or "".
    """

    x: FloatArray
    worst_cycle_s: float
    worst_order: tuple[str, ...]
    reason: str

    @property
    def feasible(self) -> bool:
        """Whether the candidate loaded and every order planned and verified."""
        return not self.reason

    def score(self, space: LayoutSpace) -> float:
        """What the optimiser minimises [s]."""
        if self.feasible:
            return self.worst_cycle_s
        return PENALTY_S * (1.0 + spacing_deficit(space, self.x))


def spacing_deficit(space: LayoutSpace, x: FloatArray) -> float:
    """How much the closest two nozzles lack of the spacing [m] (0 when kept)."""
    pts = {n: x[3 * i : 3 * i + 3] for i, n in enumerate(space.stations) if n in space.menu}
    worst = 0.0
    for a, b in itertools.combinations(pts.values(), 2):
        worst = max(worst, space.nozzle_spacing_m - float(np.linalg.norm(a - b)))
    return worst


def evaluate_candidate(task: tuple[LayoutSpace, FloatArray]) -> Candidate:
    """Load the candidate cell and plan every order (module level, for executors)."""
    from conebot.config import cell_from_mapping

    space, x = task
    x = np.asarray(x, dtype=float)
    deficit = spacing_deficit(space, x)
    if deficit > 0:
        return Candidate(
            x,
            math.inf,
            (),
            f"nozzles closer than {space.nozzle_spacing_m:g} m (by {deficit:.4f} m)",
        )
    try:
        cell = cell_from_mapping(candidate_document(space, x), source="candidate")
        worst = -math.inf
        which: tuple[str, ...] = ()
        for order in space.orders:
            t = plan_order(order, cell).cycle_time_s
            if t > worst:
                worst, which = t, order
    except ConebotError as exc:
        return Candidate(x, math.inf, (), str(exc).splitlines()[0][:300])
    return Candidate(x, worst, which, "")


def _objective(x: FloatArray, space: LayoutSpace) -> float:  # used only outside the map
    return evaluate_candidate((space, x)).score(space)


@dataclass(frozen=True, slots=True)
class LayoutResult:
    """A finished (or interrupted) search.

    Attributes:
        space: The search space.
        candidates: Every candidate, in evaluation order (the first is the shipped layout).
        interrupted: Ctrl-C stopped the search.
    """

    space: LayoutSpace
    candidates: tuple[Candidate, ...]
    interrupted: bool = False

    @property
    def best(self) -> Candidate:
        """The fastest feasible candidate (the shipped layout if none is faster)."""
        ok = [c for c in self.candidates if c.feasible]
        if not ok:
            raise ConebotError(
                "layout search: no feasible candidate, not even the shipped "
                "layout; see the candidates' reasons"
            )
        return min(ok, key=lambda c: c.worst_cycle_s)

    def top(self, n: int) -> list[Candidate]:
        """The n best feasible candidates, fastest first."""
        return sorted((c for c in self.candidates if c.feasible), key=lambda c: c.worst_cycle_s)[:n]


def search_layout(
    space: LayoutSpace,
    budget: int,
    seed: int = 0,
    runner: Runner | None = None,
    on_done: Callable[[int], None] | None = None,
) -> LayoutResult:
    """Differential evolution over the space with at most ``budget`` candidate evaluations.

    The population has P = clamp(budget // 4, 5, 10·D) members (the shipped layout first, the
    rest a seeded Latin hypercube) and runs budget // P − 1 generations (``best1bin``,
    deferred updating, no polishing).

    Raises:
        InputError: ``budget`` < 5 or ``seed`` < 0.
    """
    from scipy.optimize import differential_evolution
    from scipy.stats import qmc

    if budget < MIN_POPULATION:
        raise InputError.invalid(
            "budget",
            budget,
            f"an integer ≥ {MIN_POPULATION} (the smallest population differential evolution runs)",
        )
    if seed < 0:
        raise InputError.invalid("seed", seed, "an integer ≥ 0")
    D = len(space.lower)
    width = space.upper - space.lower
    fixed = width <= 0  # a zero-width range: held, not searched (scipy wants lo < hi)
    lo, hi = space.lower.copy(), space.upper.copy()
    hi[fixed] = lo[fixed] + 1e-12
    P = int(np.clip(budget // 4, MIN_POPULATION, 10 * D))
    rng = np.random.default_rng(seed)
    init = qmc.scale(qmc.LatinHypercube(d=D, seed=rng).random(P), lo, hi)
    init[0] = np.clip(space.start, lo, hi)
    log: list[Candidate] = []

    def mapper(_func: Any, xs: Any) -> list[float]:
        pts = [np.where(fixed, space.lower, np.asarray(x, dtype=float)) for x in xs]
        got = collect(
            run_tasks(evaluate_candidate, [(space, p) for p in pts], runner), len(pts), on_done
        )
        log.extend(got)
        return [c.score(space) for c in got]

    try:
        differential_evolution(
            _objective,
            list(zip(lo, hi, strict=True)),
            args=(space,),
            maxiter=budget // P - 1,
            popsize=P,
            init=init,
            rng=rng,
            polish=False,
            updating="deferred",
            workers=mapper,
            tol=0.0,
            atol=0.0,
        )
    except Interrupted as exc:
        log.extend(c for c in exc.partial if c is not None)
        return LayoutResult(space, tuple(log), interrupted=True)
    return LayoutResult(space, tuple(log))


def dump_toml(doc: Mapping[str, Any]) -> str:
    """A TOML document (the subset cells use: tables, arrays of tables, strings, numbers,
    booleans, flat lists); floats with ``repr`` so they read back exactly.

    Example:
        >>> print(dump_toml({"cell": {"name": "x", "max_cycle_s": 27.0}}), end="")
        [cell]
        name = "x"
        max_cycle_s = 27.0
    """
    out: list[str] = []

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, float):
            return "inf" if v == math.inf else "-inf" if v == -math.inf else repr(v)
        if isinstance(v, int):
            return str(v)
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise InputError.invalid("TOML value", v, "a string, number, boolean or list")

    def key(k: str) -> str:
        return k if k.replace("_", "").replace("-", "").isalnum() else value(k)

    def table(path: str, t: Mapping[str, Any]) -> None:
        plain = {
            k: v
            for k, v in t.items()
            if not isinstance(v, Mapping)
            and not (isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v))
        }
        if plain or not path:
            if path:
                out.append(f"[{path}]")
            out.extend(f"{key(k)} = {value(v)}" for k, v in plain.items())
            out.append("")
        for k, v in t.items():
            sub = f"{path}.{key(k)}" if path else key(k)
            if isinstance(v, Mapping):
                table(sub, v)
            elif isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
                for item in v:
                    out.append(f"[[{sub}]]")
                    out.extend(f"{key(a)} = {value(b)}" for a, b in item.items())
                    out.append("")

    table("", doc)
    text = "\n".join(out).strip("\n") + "\n"
    return text


def cell_document(path_or_name: str) -> dict[str, Any]:
    """The parsed TOML of a cell file, or of a shipped cell by name (as :func:`load_cell`)."""
    import tomllib
    from importlib import resources
    from pathlib import Path

    from conebot.config import SHIPPED, read_toml

    if path_or_name in SHIPPED and not Path(path_or_name).exists():
        text = resources.files("conebot.data").joinpath(f"{path_or_name}.toml").read_text("utf-8")
        return tomllib.loads(text)
    return dict(read_toml(path_or_name))
