"""Cell-layout search: where the stations go (and how long the links are) for the fastest
worst-case order.

**Variables.** The cone, customer and flavor (nozzle) stations — home stays where it is — each
as a TCP position in a box about its shipped position (default ± :data:`DEFAULT_SPAN_M`: the
counter area), and with ``vary`` ``"links"`` or ``"both"`` the lengths a2, a3, a4 within
± :data:`DEFAULT_LINK_FRACTION` of the shipped arm. A joint-space station is searched as the
TCP position it reaches. Nozzles keep at least ``nozzle_spacing_m`` between them.

**Objective.** The worst cycle time over the orders (default: every order of the menu). Each
candidate is a real cell document: it is loaded by :func:`conebot.config.cell_from_mapping`
(reach, usable IK branches, singularity margin and clearance at every station) and every order
is planned and verified by :func:`conebot.plan_order` (limits, margin, clearance over the
whole cycle). A candidate that fails any of these is infeasible and scores
:data:`PENALTY_S` (plus its spacing deficit); its reason is kept.

**Optimiser.** scipy's differential evolution (scipy is already a dependency): it needs no
gradients of this piecewise objective, takes bounds directly, evaluates a whole generation at
once through any map (``workers=``, here :func:`conebot.sweep.execution.run_tasks`, so any
executor), and with ``updating="deferred"`` and a seeded generator its course does not depend
on which worker finished first — the search is bit-identical serially, in a pool and on Dask.
Optuna's TPE asks for one trial at a time and, run in parallel, its choices depend on the
order trials finish. The shipped layout is a member of the first population, so the best found
is never worse than the shipped cell.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConebotError, InputError
from conebot.ik.closed_form import workspace_excess
from conebot.model.cell import Cell
from conebot.planning.planner import plan_order
from conebot.sweep.execution import Interrupted, Runner, collect, run_tasks

Vary = Literal["stations", "links", "both"]
VARY: tuple[Vary, ...] = ("stations", "links", "both")
DEFAULT_SPAN_M = (0.10, 0.10, 0.05)
"""Half-widths (x, y, z) of each station's box about its shipped position [m]."""
DEFAULT_LINK_FRACTION = 0.2
"""Links a2, a3, a4 vary within ±20 % of the shipped arm."""
DEFAULT_NOZZLE_SPACING_M = 0.12
"""Smallest distance between two flavor stations (nozzles) [m]."""
PENALTY_S = 1e4
"""Score of an infeasible candidate [s] (far above any cycle a cell allows)."""
MIN_POPULATION = 5
LINKS = ("a2_m", "a3_m", "a4_m")


@dataclass(frozen=True, slots=True)
class LayoutSpace:
    """What the search may change, within which bounds.

    Attributes:
        document: The cell's TOML document (parsed) that candidates are made from.
        stations: Names of the stations searched, in vector order (3 coordinates each).
        lower: Lower bounds of the decision vector (D,) [m].
        upper: Upper bounds (D,) [m].
        start: The shipped cell's vector (D,) [m].
        links: Whether a2, a3, a4 follow the station coordinates in the vector.
        nozzle_spacing_m: Smallest distance between flavor stations [m].
        orders: The orders whose worst cycle time is minimised.
    """

    document: Mapping[str, Any]
    stations: tuple[str, ...]
    lower: FloatArray
    upper: FloatArray
    start: FloatArray
    links: bool
    nozzle_spacing_m: float
    orders: tuple[tuple[str, ...], ...]
    menu: tuple[str, ...] = field(default=())


def layout_space(cell: Cell, document: Mapping[str, Any], vary: Vary = "stations",
                 span_m: Sequence[float] = DEFAULT_SPAN_M,
                 link_fraction: float = DEFAULT_LINK_FRACTION,
                 nozzle_spacing_m: float = DEFAULT_NOZZLE_SPACING_M,
                 orders: Sequence[tuple[str, ...]] | None = None,
                 boxes: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
                 ) -> LayoutSpace:  # fmt: skip
    """The search space for a cell (``document`` is the TOML it was loaded from).

    Args:
        cell: The loaded cell.
        document: Its parsed TOML.
        vary: ``"stations"``, ``"links"`` or ``"both"``.
        span_m: Half-widths of each station's box [m] (x, y, z), each ≥ 0.
        link_fraction: Relative range of a2, a3, a4, in [0, 0.9].
        nozzle_spacing_m: Smallest distance between flavor stations [m].
        orders: Orders to minimise the worst cycle of (default: all of the menu).
        boxes: Explicit (lower, upper) corners per station name, replacing the span there.

    Raises:
        InputError: A bad ``vary``, span or fraction, or a station whose box holds no position
            the arm can reach with the cone level.
    """
    if vary not in VARY:
        raise InputError.invalid("vary", vary, ", ".join(VARY))
    span = np.asarray(span_m, dtype=float)
    if span.shape != (3,) or not np.all(np.isfinite(span) & (span >= 0)):
        raise InputError.invalid("span_m", list(span_m), "3 finite half-widths ≥ 0 [m]")
    if not (0.0 <= link_fraction <= 0.9):
        raise InputError.invalid("link_fraction", link_fraction, "0..0.9")
    searched = (vary in ("stations", "both"))
    names = tuple(n for n in cell.stations if n != "home") if searched else ()
    lo, hi, x0 = [], [], []
    for n in names:
        p = cell.station_tcp(n)
        a, b = ((np.asarray(boxes[n][0], float), np.asarray(boxes[n][1], float))
                if boxes and n in boxes else (p - span, p + span))  # fmt: skip
        _check_box(cell, n, a, b)
        lo += a.tolist()
        hi += b.tolist()
        x0 += np.clip(p, a, b).tolist()
    links = vary in ("links", "both")
    if links:
        for v in (cell.arm.a2, cell.arm.a3, cell.arm.a4):
            lo.append(v * (1 - link_fraction))
            hi.append(v * (1 + link_fraction))
            x0.append(v)
    if not lo or np.all(np.array(hi) - np.array(lo) <= 0):
        raise InputError("layout search: nothing to vary (every range is empty)")
    from conebot.planning.planner import all_orders

    use = tuple(tuple(o) for o in orders) if orders else tuple(all_orders(cell))
    return LayoutSpace(document, names, np.array(lo), np.array(hi), np.array(x0), links,
                       float(nozzle_spacing_m), use, cell.menu)  # fmt: skip


def _check_box(cell: Cell, name: str, lo: FloatArray, hi: FloatArray) -> None:
    """A station's box must be well formed and hold a position the arm reaches level."""
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo) & (lo <= hi)):
        raise InputError.invalid(f"bounds of station {name!r}", [lo.tolist(), hi.tolist()],
                                 "lower ≤ upper corners, 3 finite numbers each [m]")  # fmt: skip
    g = np.linspace(0, 1, 5)
    pts = lo + (hi - lo) * np.array(list(itertools.product(g, g, g)))
    if np.all(workspace_excess(cell.arm, pts) > 0):
        box = ", ".join(f"{c} ∈ [{a:.3f}, {b:.3f}]" for c, a, b in zip("xyz", lo, hi, strict=True))
        raise InputError(f"bounds of station {name!r} ({box} m) hold no position the arm "
                         f"'{cell.arm.name}' can reach with the cone level; allowed: a box "
                         "that meets its workspace")  # fmt: skip


def candidate_document(space: LayoutSpace, x: FloatArray, name: str | None = None
                       ) -> dict[str, Any]:  # fmt: skip
    """The TOML document of the candidate ``x`` (stations as ``position_m``)."""
    doc = copy.deepcopy(dict(space.document))
    st = doc["stations"]
    keys = {" ".join(k.split()).lower(): k for k in st}
    for i, n in enumerate(space.stations):
        t = {k: v for k, v in st[keys[n]].items() if k not in ("q_deg", "q_rad", "branch")}
        t["position_m"] = [float(v) for v in x[3 * i : 3 * i + 3]]
        st[keys[n]] = t
    if space.links:
        arm = dict(doc["arm"])
        for k, v in zip(LINKS, x[3 * len(space.stations) :], strict=True):
            arm[k] = float(v)
        doc["arm"] = arm
    cell = dict(doc.get("cell", {}))
    cell["name"] = name or f"{cell.get('name', 'cell')}-layout"
    doc["cell"] = cell
    return doc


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
        return Candidate(x, math.inf, (), f"nozzles closer than {space.nozzle_spacing_m:g} m "
                         f"(by {deficit:.4f} m)")  # fmt: skip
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
            raise ConebotError("layout search: no feasible candidate, not even the shipped "
                               "layout; see the candidates' reasons")  # fmt: skip
        return min(ok, key=lambda c: c.worst_cycle_s)

    def top(self, n: int) -> list[Candidate]:
        """The n best feasible candidates, fastest first."""
        return sorted((c for c in self.candidates if c.feasible),
                      key=lambda c: c.worst_cycle_s)[:n]  # fmt: skip


def search_layout(space: LayoutSpace, budget: int, seed: int = 0, runner: Runner | None = None,
                  on_done: Callable[[int], None] | None = None) -> LayoutResult:  # fmt: skip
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
        raise InputError.invalid("budget", budget, f"an integer ≥ {MIN_POPULATION} (the "
                                 "smallest population differential evolution runs)")  # fmt: skip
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
        got = collect(run_tasks(evaluate_candidate, [(space, p) for p in pts], runner),
                      len(pts), on_done)  # fmt: skip
        log.extend(got)
        return [c.score(space) for c in got]

    try:
        differential_evolution(
            _objective, list(zip(lo, hi, strict=True)), args=(space,), maxiter=budget // P - 1,
            popsize=P, init=init, rng=rng, polish=False, updating="deferred", workers=mapper,
            tol=0.0, atol=0.0,
        )  # fmt: skip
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
        plain = {k: v for k, v in t.items() if not isinstance(v, Mapping)
                 and not (isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v))}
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
