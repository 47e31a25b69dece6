"""Roadmap: the complete fallback for legs that the straight move, the vias and the detours
cannot serve — a lattice search in the level configuration space.

(q1, q2, q3) within the joint limits on a ``LATTICE_POINTS``-per-joint lattice, 26-connected,
q4 from the level formula; points kept by necessary conditions only, Dijkstra (scipy) with
lazy edge checks by the exact tests of every other leg, the path shortcut greedily, the vias
joined by rest-to-rest straight moves. Resolution complete within a budget of ``MAX_ROUNDS``
graph searches and ``EXACT_CHECK_BUDGET`` exact move checks per leg; a refusal says which
("searched exhaustively" or "within the budget"). Ends on opposite sides of the base axis or
the elbow are refused at once (every level path between them crosses a singular set). In
full, with what it does not cover: docs/planning.md, "The fallback: a lattice search".
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.pairs import make_pairs, pair_distances
from conebot.model.cell import Cell
from conebot.model.distance import point_box_distance
from conebot.model.kinematics import joint_origins, level_configuration
from conebot.model.singularity import elbow_angle, level_radial, singularity_margin
from conebot.planning.detours import exactly_clear
from conebot.planning.legs import Leg, min_margins, straight_leg
from conebot.trajectory import Law, plan_move

LATTICE_POINTS = 48
"""Lattice points per joint (q1, q2, q3) across its position limits."""
AXIS_POINTS = 9
"""Points on each link's axis for the upper bound on its distance to a box."""
SCREEN_POINTS = 24
"""Samples of a straight move in the cheap (necessary) screen before the exact check."""
EXACT_CHECK_BUDGET = 240
"""Exact straight-move checks (margin and continuous-time clearance) one leg may spend."""
MAX_ROUNDS = 400
"""Graph searches one leg may spend (each drops the edges of its path that fail a check)."""
_OFFSETS = [d for d in itertools.product((-1, 0, 1), repeat=3) if any(d)]


@dataclass(frozen=True, slots=True)
class Lattice:
    """The cell's lattice: its points and which are kept (built once per planning call, shared
    by every leg the fallback plans in it).

    Attributes:
        cell: The cell.
        law: The law the moves are timed with.
        axes: Each joint's lattice values (3, LATTICE_POINTS) [rad].
        q: Every lattice point's level configuration (LATTICE_POINTS³, 4) [rad].
        free: Which points are kept (see the module docstring), (LATTICE_POINTS³,).
        edges: The lattice edges between kept points, (source ids, target ids), each once.
    """

    cell: Cell
    law: Law
    axes: FloatArray
    q: FloatArray
    free: np.ndarray
    edges: tuple[np.ndarray, np.ndarray]


class Fallback:
    """The fallback of one planning call: the lattice is built on the first leg that needs it.

    Attributes:
        calls: Legs asked of it so far.
        served: Legs it found a path for.
    """

    def __init__(self, cell: Cell, law: Law) -> None:
        self.cell, self.law = cell, law
        self.lattice: Lattice | None = None
        self.calls = self.served = 0

    def __call__(self, qa: FloatArray, qb: FloatArray, why: str) -> Leg | str:
        """The roadmap's leg from qa to qb, or ``why`` (the other ways' reason) with its own."""
        self.calls += 1
        apart = separated(self.cell, qa, qb)
        if apart is not None:
            return f"{why}; {apart}"
        if self.lattice is None:
            self.lattice = build_lattice(self.cell, self.law)
        leg = roadmap_leg(self.lattice, qa, qb)
        if isinstance(leg, str):
            return f"{why}; {leg}"
        self.served += 1
        return leg


def build_lattice(cell: Cell, law: Law) -> Lattice:
    """The lattice of a cell (see the module docstring), for moves under ``law``."""
    lim = cell.arm.limits
    axes = np.array(
        [np.linspace(lim.position_min[j], lim.position_max[j], LATTICE_POINTS) for j in range(3)]
    )
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    q = level_configuration(cell.arm, grid)
    free = lim.within(q) & (singularity_margin(cell.arm, grid) >= cell.singularity_margin_m)
    free[free] = _excess(cell, q[free]) >= 0.0
    return Lattice(cell, law, axes, q, free, _lattice_edges(free))


def _excess(cell: Cell, q: FloatArray) -> FloatArray:
    """A value with the sign of an upper bound on the smallest (distance − need) over every
    pair at each q (m, 4) [m]: ≥ 0 wherever every pair might keep its need.

    The link–box distances are bounded above by sampled points of each link's axis (where the
    sphere around the link, a lower bound, does not already show it clear; there the bound
    itself stands in, > 0); the cone, floor and self pairs are exact
    (:func:`~conebot.collision.pairs.pair_distances`).
    """
    g = cell.geometry
    pairs = [p for p in make_pairs(cell, ()) if not (p.kind == "box" and p.shape != "cone")]
    d = pair_distances(cell, pairs, (), np.zeros(len(q)), q)
    need = np.array([cell.clearance_m if p.kind in ("box", "floor") else 0.0 for p in pairs])
    out: FloatArray = np.min(d - need, axis=1, initial=math.inf)
    o = joint_origins(cell.arm, q)  # (m, 5, 3): link i joins origins i and i + 1
    a, b = o[:, :4], o[:, 1:]
    half = 0.5 * np.linalg.norm(b - a, axis=-1)
    radius = np.array(g.link_radius)
    f = np.linspace(0.0, 1.0, AXIS_POINTS)[:, None]
    for box in g.boxes:
        value = point_box_distance(0.5 * (a + b), box) - half - radius - cell.clearance_m
        near = np.nonzero(value <= 0.0)  # (node, link) pairs the sphere does not clear
        pa, pb = a[near], b[near]
        pts = pa[:, None] + f[None] * (pb - pa)[:, None]  # (k, F, 3)
        upper = point_box_distance(pts, box).min(axis=1) - radius[near[1]] - cell.clearance_m
        value[near] = upper
        out = np.minimum(out, value.min(axis=1))
    return out


def separated(cell: Cell, qa: FloatArray, qb: FloatArray) -> str | None:
    """Why no level path from qa to qb keeps a positive singularity margin, at any resolution,
    or None: the radial coordinate r and sin(elbow angle) vanish only on singular sets, so
    their signs are the same all along such a path.

    Example:
        >>> from conebot.config import load_cell
        >>> home = load_cell("compact").station("home")
        >>> home.branches
        ('front-elbow-up', 'front-elbow-down')
        >>> separated(load_cell("compact"), *home.options)
        'no level path: its ends bend the elbow opposite ways (across a singular set)'
    """
    if np.sign(level_radial(cell.arm, qa[:3])) != np.sign(level_radial(cell.arm, qb[:3])):
        return "no level path: its ends lie on opposite sides of the base axis (a singular set)"
    ea, eb = elbow_angle(cell.arm, qa[2]), elbow_angle(cell.arm, qb[2])
    if np.sign(np.sin(ea)) != np.sign(np.sin(eb)):
        return "no level path: its ends bend the elbow opposite ways (across a singular set)"
    return None


def roadmap_leg(lattice: Lattice, qa: FloatArray, qb: FloatArray) -> Leg | str:
    """A collision-free, singularity-free level path from qa to qb on the lattice, shortcut
    and timed as rest-to-rest straight moves (see the module docstring); else why not, naming
    the lattice and the budget.

    Example:
        >>> from conebot.config import load_cell
        >>> cell = load_cell("compact")
        >>> home, mango = cell.station("home").options[0], cell.station("mango").options[0]
        >>> leg = roadmap_leg(build_lattice(cell, "jerk"), home, mango)
        >>> leg.kind, bool(np.allclose(leg.moves[-1].q_to, mango))
        ('roadmap', True)
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    cell, law = lattice.cell, lattice.law
    apart = separated(cell, qa, qb)
    if apart is not None:
        return apart
    n, nodes = LATTICE_POINTS, len(lattice.q)
    src, dst = lattice.edges
    ends = [_around(lattice, qa), _around(lattice, qb)]
    src = np.concatenate([src, np.full(len(ends[0]), nodes), np.full(len(ends[1]), nodes + 1)])
    dst = np.concatenate([dst, ends[0], ends[1]])
    q_all = np.vstack([lattice.q, qa, qb])
    v = np.array([x if math.isfinite(x) else 1.0 for x in cell.arm.limits.velocity])
    weight = np.linalg.norm((q_all[dst] - q_all[src]) / v, axis=1) + 1e-12
    alive = np.ones(len(src), dtype=bool)
    checks = 0

    def check(i: int, j: int) -> bool:
        nonlocal checks
        checks += 1
        return _exactly_ok(cell, law, q_all[i], q_all[j])

    for _ in range(MAX_ROUNDS):
        m = nodes + 2
        graph = csr_matrix((weight[alive], (src[alive], dst[alive])), shape=(m, m))
        _, pred = dijkstra(graph, directed=False, indices=nodes, return_predecessors=True)
        if pred[nodes + 1] < 0:
            return (
                f"no level path on the {n}³ joint lattice keeps the singularity margin "
                f"{cell.singularity_margin_m:g} m and the clearance {cell.clearance_m:g} m "
                f"(searched exhaustively, {checks} exact move checks)"
            )
        path = [nodes + 1]
        while path[-1] != nodes:
            path.append(int(pred[path[-1]]))
        path.reverse()
        # the path's edges that fail the screen (no exact check needed): drop them all at once
        bad = [
            k
            for k in range(len(path) - 1)
            if not _screened(cell, q_all[path[k]], q_all[path[k + 1]])
        ]
        if bad:
            for k in bad:
                _drop(alive, src, dst, path[k], path[k + 1])
            continue
        if checks >= EXACT_CHECK_BUDGET:
            break
        vias = _shortcut(cell, q_all, path, check, lambda: checks < EXACT_CHECK_BUDGET)
        if isinstance(vias, tuple):  # an edge failed the exact test: drop it, search again
            _drop(alive, src, dst, *vias)
            continue
        if vias is None:
            break
        leg = _timed(cell, law, [q_all[k] for k in vias])
        if leg is not None:
            return leg
        break  # the exact check of the chain disagrees with its moves': give up (never seen)
    return (
        f"no level path found within the budget ({MAX_ROUNDS} searches, "
        f"{EXACT_CHECK_BUDGET} exact move checks) on the {n}³ joint lattice"
    )


def _drop(alive: np.ndarray, src: np.ndarray, dst: np.ndarray, a: int, b: int) -> None:
    """Remove the edge a–b (stored once, either way round) from the graph."""
    alive[((src == a) & (dst == b)) | ((src == b) & (dst == a))] = False


def _lattice_edges(free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every edge (i < j by offset direction) between two kept lattice points, as flat ids."""
    n = LATTICE_POINTS
    ids = np.arange(n**3).reshape(n, n, n)
    ok = free.reshape(n, n, n)
    src, dst = [], []
    for d in _OFFSETS:
        if d <= (0, 0, 0):  # each undirected edge once
            continue
        a = tuple(slice(max(-x, 0), n - max(x, 0)) for x in d)
        b = tuple(slice(max(x, 0), n + min(x, 0)) for x in d)
        both = ok[a] & ok[b]
        src.append(ids[a][both])
        dst.append(ids[b][both])
    return np.concatenate(src), np.concatenate(dst)


def _around(lattice: Lattice, q: FloatArray) -> np.ndarray:
    """The kept lattice points of the 3 × 3 × 3 block around q's nearest one, flat ids."""
    n = LATTICE_POINTS
    step = lattice.axes[:, 1] - lattice.axes[:, 0]
    near = np.rint((q[:3] - lattice.axes[:, 0]) / step).astype(int)
    out = []
    for d in itertools.product((-1, 0, 1), repeat=3):
        k = near + np.array(d)
        if np.all((k >= 0) & (k < n)):
            flat = int(np.ravel_multi_index(tuple(k), (n, n, n)))
            if lattice.free[flat]:
                out.append(flat)
    return np.array(out, dtype=int)


def _screened(cell: Cell, qa: FloatArray, qb: FloatArray) -> bool:
    """Necessary for :func:`_exactly_ok`: the margin and the distance bounds at samples."""
    s = np.linspace(0.0, 1.0, SCREEN_POINTS)[:, None]
    q = qa + s * (qb - qa)
    if float(np.min(singularity_margin(cell.arm, q[:, :3]))) < cell.singularity_margin_m:
        return False
    return bool(np.min(_excess(cell, q)) >= 0.0)


def _exactly_ok(cell: Cell, law: Law, qa: FloatArray, qb: FloatArray) -> bool:
    """The straight move qa → qb keeps the margin (:func:`min_margins`) and the clearance
    (continuous-time), after the screen."""
    if not _screened(cell, qa, qb):
        return False
    if float(min_margins(cell, qa[None], qb[None])[0]) < cell.singularity_margin_m:
        return False
    return exactly_clear(cell, (plan_move(qa, qb, cell.arm.limits, law),))


def _shortcut(
    cell: Cell,
    q: FloatArray,
    path: list[int],
    check: Callable[[int, int], bool],
    more: Callable[[], bool],
) -> list[int] | tuple[int, int] | None:
    """The path's vertices kept by greedy shortcutting (farthest reachable first), or the
    edge (i, j) that failed the exact test itself, or None when the budget ran out."""
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        for j in range(len(path) - 1, i, -1):
            if not more():
                return None
            if j > i + 1 and not _screened(cell, q[path[i]], q[path[j]]):
                continue
            if check(path[i], path[j]):
                break
            if j == i + 1:
                return (path[i], path[j])
        out.append(path[j])
        i = j
    return out


def _timed(cell: Cell, law: Law, pts: list[FloatArray]) -> Leg | None:
    """Rest-to-rest straight legs through the points, as one leg, if they keep the margin and
    (exactly) the clearance."""
    legs = [straight_leg(cell, pts[k], pts[k + 1], law) for k in range(len(pts) - 1)]
    ok = [lg for lg in legs if isinstance(lg, Leg)]
    if len(ok) != len(legs):
        return None
    moves = tuple(mv for lg in ok for mv in lg.moves)
    if not exactly_clear(cell, moves):
        return None
    return Leg(moves, sum(lg.duration for lg in ok), sum(lg.slowdown for lg in ok), "roadmap")
