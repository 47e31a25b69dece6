"""The types of a planned order cycle: segments, the plan, and the verifier's report.

A :class:`Plan` is a timeline of :class:`Segment` s — straight level moves
(:class:`~conebot.trajectory.move.Move`) and dwells at stations — evaluated at any time; built
by :func:`conebot.planning.planner.plan_order` and checked by
:func:`conebot.planning.verify.verify_plan`, whose :class:`VerificationReport` the plan
carries. The types depend only on this room, so they live here, below the planner, the
verifier and the collision check that read them (and the rooms of every tier above).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Literal, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.trajectory import Law, Move
from conebot.trajectory.profile import Side

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class VerificationReport:
    """What the verifier measured (see :mod:`conebot.planning.verify`).

    Attributes:
        ok: Every check passed.
        failures: One line per failed check.
        samples: Number of instants checked.
        limits_ok: Positions, velocities, accelerations and jerks within limits.
        level_error_max_rad: Largest |pitch| of link 4 [rad].
        min_singularity_margin_m: Smallest margin [m].
        max_cone_accel_mps2: Largest TCP acceleration [m/s²]; NaN when the cell sets no
            bound (then it is not computed).
        max_velocity_ratio: Largest |q̇_j| / v_j (≤ 1 passes).
        max_acceleration_ratio: Largest |q̈_j| / a_j.
        max_jerk_ratio: Largest |q⃛_j| / jerk_j (inf where an acceleration step meets a
            finite jerk bound).
        checks: Each check's name and whether it passed.
        route: The stations the motion visits, in order, derived from the motion itself.
        dwells_s: How long the arm rests at each of them [s], derived from the motion.
        cycle_time_s: When the motion ends [s], derived from the timeline (not the plan's
            claim); NaN when the timeline is malformed.
        min_clearance_m: Smallest distance from any link or the cone to any fixture or to the
            arm itself over the whole cycle [m] (continuous-time; NaN when not checked).
        clearance_pair: (shape, fixture or link) of that minimum.
        clearance_t_s: When it occurs [s].
        contacts: ``(start_s, end_s, shape, fixture, min_distance_m)`` of every interval in
            which a pair comes closer than the cell allows.
        peak_torque_ratio: Per joint the largest |τ_j| / limit_j over the cycle with the
            growing payload (≤ 1 passes); empty when the arm has no inertial model.
        torque_slowdowns: Per move, the smallest k ≥ 1 from which that move played k or more
            times slower stays within the motor limits (inf: the arm cannot hold still);
            empty without an inertial model. The planner slows moves by these.
        max_protective_m: The largest protective separation distance S_p over the moves, at
            full rate [m] (:mod:`conebot.planning.sensing`).
        sensing_need_m: How far from the arm the people tracker must see for this plan [m]
            (the largest need over the moves; ``checks["sensing_range_ok"]`` holds it to the
            cell's ``sensing_range_m`` and entry zones).
        sensing_need_at: Where that need is (the move's label and start time).
    """

    ok: bool
    failures: tuple[str, ...]
    samples: int
    limits_ok: bool
    level_error_max_rad: float
    min_singularity_margin_m: float
    max_cone_accel_mps2: float
    max_velocity_ratio: float
    max_acceleration_ratio: float
    max_jerk_ratio: float
    checks: dict[str, bool] = field(default_factory=dict)
    route: tuple[str, ...] = ()
    dwells_s: tuple[float, ...] = ()
    cycle_time_s: float = math.nan
    min_clearance_m: float = math.nan
    clearance_pair: tuple[str, str] = ("", "")
    clearance_t_s: float = math.nan
    contacts: tuple[tuple[float, float, str, str, float], ...] = ()
    peak_torque_ratio: tuple[float, ...] = ()
    torque_slowdowns: tuple[float, ...] = ()
    max_protective_m: float = math.nan
    sensing_need_m: float = math.nan
    sensing_need_at: str = ""


SegmentKind = Literal["move", "dwell"]


@dataclass(frozen=True, slots=True)
class Segment:
    """One piece of the timeline.

    Attributes:
        kind: ``"move"`` or ``"dwell"``.
        start_s: Start time within the cycle [s].
        duration_s: Duration [s].
        origin: Station the segment starts at ("via" for a via point).
        target: Station it ends at (== origin for a dwell).
        label: Human-readable step ("to chocolate", "dispensing chocolate").
        q_from: Configuration at the start (4,) [rad].
        q_to: Configuration at the end (4,) [rad].
        move: The move (None for a dwell).
    """

    kind: SegmentKind
    start_s: float
    duration_s: float
    origin: str
    target: str
    label: str
    q_from: FloatArray
    q_to: FloatArray
    move: Move | None = None


@dataclass(frozen=True, slots=True)
class Plan:
    """A planned order cycle.

    Attributes:
        order: Flavors, bottom first.
        cell_name: The cell it was planned for.
        law: Time law of the moves.
        segments: The timeline.
        arrivals: (station, configuration) at each station arrival, in route order.
        cycle_time_s: Total duration including dwells [s].
        cone_slowdown_s: Time added by the cone acceleration bound [s].
        branches: IK branch chosen at each arrival (``joints`` for joint-space stations).
        verification: The verifier's report; :func:`~conebot.planning.planner.plan_order`
            returns only plans whose report passed. None for a plan built by hand.
        sensing_slowdown_s: Time the people sensor's range added to the moves [s]
            (:mod:`conebot.planning.sensing`): what the sensor costs.
    """

    order: tuple[str, ...]
    cell_name: str
    law: Law
    segments: tuple[Segment, ...]
    arrivals: tuple[tuple[str, FloatArray], ...]
    cycle_time_s: float
    cone_slowdown_s: float
    branches: tuple[str, ...]
    verification: VerificationReport | None = None
    sensing_slowdown_s: float = 0.0

    @property
    def moves(self) -> tuple[Segment, ...]:
        """The move segments."""
        return tuple(s for s in self.segments if s.kind == "move")

    @property
    def breakpoints(self) -> FloatArray:
        """Segment boundaries and every law breakpoint [s] (where extrema can occur)."""
        ts = [0.0]
        for seg in self.segments:
            ts.append(seg.start_s + seg.duration_s)
            if seg.move is not None:
                ts.extend(seg.start_s + x for x in seg.move.profile.t)
        return np.unique(np.array(ts))

    def segment_index(self, t: ArrayLike, side: Side = "right") -> np.ndarray:
        """Index of the segment active at each time t (clipped to the cycle).

        At a segment boundary: the segment that starts there, or with ``side="left"`` the one
        that ends there.
        """
        starts = np.array([s.start_s for s in self.segments])
        idx = np.searchsorted(starts, np.asarray(t), side=side) - 1
        return np.clip(idx, 0, len(starts) - 1)

    def evaluate(
        self, t: ArrayLike, side: Side = "right"
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """q, q̇, q̈, q⃛ at cycle times t (any shape) [s], each (..., 4).

        At a segment boundary or a law breakpoint the right-hand limit, or with
        ``side="left"`` the left-hand one (where the acceleration steps, both matter).

        All times at once, whatever segment they fall in: the segments' law pieces are laid
        out as one table (built on every call, never cached on the plan), each time finds its
        segment and then its piece on the cycle's clock (at t = segment start + breakpoint,
        as :attr:`breakpoints` has it, the piece the breakpoint starts, or with
        ``side="left"`` ends), and the cubic is evaluated with the same operations as
        :meth:`conebot.trajectory.Move.evaluate`.
        """
        out = self._at(t, side, derivatives=True)
        return out[0], out[1], out[2], out[3]

    def positions(self, t: ArrayLike, side: Side = "right") -> FloatArray:
        """q at cycle times t (any shape) [s], (..., 4): :meth:`evaluate`'s first output, to
        the bit, without computing the derivatives."""
        return self._at(t, side, derivatives=False)[0]

    def _at(self, t: ArrayLike, side: Side, derivatives: bool) -> list[FloatArray]:
        ta = np.asarray(t, dtype=np.float64)
        flat = ta.reshape(-1)
        if not self.segments:  # a degenerate hand-built plan: nothing moves
            return [np.zeros((*ta.shape, 4)) for _ in range(4 if derivatives else 1)]
        tab = scoped(self.segments, None, "pieces", lambda: _PieceTable(self.segments))
        idx = self.segment_index(flat, side)
        local = flat - tab.start[idx]  # the time within the segment
        end = tab.end[idx]
        tc = np.clip(local, 0.0, end)
        # the piece: found on the cycle's clock among its own segment's pieces. Where all the
        # plan's pieces are in time order, one search over all of them finds the same piece
        # (every earlier segment's pieces start before t, every later one's after); a
        # hand-built plan whose segment is shorter than its law has them out of order, and
        # each time is then compared with its own segment's pieces only.
        if tab.in_order:
            count = np.searchsorted(tab.at_all, flat, side) - tab.first[idx]
        else:
            at = tab.padded_starts()[idx]
            count = np.count_nonzero(
                at <= flat[:, None] if side == "right" else at < flat[:, None], axis=1
            )
        g = tab.first[idx] + np.clip(count - 1, 0, tab.pieces[idx] - 1)
        tau = tc - tab.t0[g]
        jj, a0, v0, p0 = tab.j[g], tab.a[g], tab.v[g], tab.p[g]
        pos = p0 + v0 * tau + a0 * tau * tau / 2 + jj * tau**3 / 6
        d = np.take(tab.delta, idx, axis=0)
        shape = (*ta.shape, 4)
        out = [(np.take(tab.q_from, idx, axis=0) + pos[:, None] * d).reshape(shape)]
        if derivatives:
            vel = v0 + a0 * tau + jj * tau * tau / 2
            acc = a0 + jj * tau
            rest = (local > end) | (local < 0) if side == "left" else (local >= end) | (local < 0)
            for x in (vel, acc, jj):  # at rest outside the law (in place: fresh arrays)
                x[rest] = 0.0
            out += [(x[:, None] * d).reshape(shape) for x in (vel, acc, jj)]
        return out

    def sample(self, dt: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """Uniform samples ``(t, q, q̇, q̈)`` with step dt [s], last sample at the cycle end."""
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"dt must be finite and > 0, got {dt}")
        n = math.floor(self.cycle_time_s / dt + 1e-9)
        t: FloatArray = np.arange(n + 1, dtype=np.float64) * dt
        if t[-1] < self.cycle_time_s:
            t = np.append(t, self.cycle_time_s)
        q, qd, qdd, _ = self.evaluate(t)
        return t, q, qd, qdd


_SHARED = threading.local()


@contextmanager
def shared_work() -> Iterator[None]:
    """Within the block (on this thread), work on a plan is done once and shared: its piece
    table (not rebuilt on each evaluation: :func:`~conebot.planning.verify.verify_plan`
    evaluates one plan some fifteen times) and what :func:`scoped` keeps. Keyed by the
    identity of the plan's segments tuple (immutable; held, so the id is not reused); outside
    such a block nothing is kept. Blocks nest (an inner one shares the outer one's work)."""
    previous = getattr(_SHARED, "memo", None)
    _SHARED.memo = {} if previous is None else previous
    try:
        yield
    finally:
        _SHARED.memo = previous


def scoped(segments: tuple[Segment, ...], other: object, tag: object, make: Callable[[], T]) -> T:
    """``make()``, or inside a :func:`shared_work` block the value it gave before for the same
    segments tuple, the same ``other`` object (e.g. the cell) and an equal ``tag``."""
    memo: dict[object, tuple[object, object, object]] | None = getattr(_SHARED, "memo", None)
    if memo is None:
        return make()
    key = (id(segments), id(other), tag)
    hit = memo.get(key)
    if hit is None or hit[0] is not segments or hit[1] is not other:
        hit = memo[key] = (segments, other, make())
    return hit[2]  # type: ignore[return-value]


class _PieceTable:
    """Every segment's constant-jerk pieces in flat arrays, for :meth:`Plan.evaluate`.

    Per segment: its start, its law's duration (a dwell's: its own, one resting piece), its
    first piece's row, its number of pieces, when each of its pieces starts on the cycle's
    clock (segment start + breakpoint, as :attr:`Plan.breakpoints` has it), and the start
    configuration and Δq of its move (a dwell: its q_from and Δq = 0). Per piece (row): when
    it starts within its segment, and s, ṡ, s̈ there and its jerk.
    """

    __slots__ = (
        "a",
        "at",
        "at_all",
        "delta",
        "end",
        "first",
        "in_order",
        "j",
        "p",
        "pieces",
        "q_from",
        "start",
        "t0",
        "v",
    )

    def __init__(self, segments: tuple[Segment, ...]) -> None:
        t0: list[float] = []
        p: list[float] = []
        v: list[float] = []
        a: list[float] = []
        j: list[float] = []
        first, pieces, end, at, q_from, delta = [], [], [], [], [], []
        for seg in segments:
            first.append(len(t0))
            T: tuple[float, ...]
            if seg.move is None:
                T = (0.0, seg.duration_s)
                for x in (t0, p, v, a, j):
                    x.append(0.0)
                q_from.append(seg.q_from)
                delta.append(np.zeros(4))
            else:
                prof = seg.move.profile
                T, k = prof.t, len(prof.j)
                if not (k >= 1 and len(T) == len(prof.p) == len(prof.v) == len(prof.a) == k + 1):
                    raise InputError(
                        f"segment '{seg.label}': its law's lists have unequal "
                        "lengths (expected K + 1 t, p, v, a and K ≥ 1 j)"
                    )
                t0 += prof.t[:k]
                p += prof.p[:k]
                v += prof.v[:k]
                a += prof.a[:k]
                j += prof.j
                q_from.append(seg.move.q_from)
                delta.append(seg.move.delta)
            pieces.append(len(T) - 1)
            end.append(T[-1])
            at.append([seg.start_s + x for x in T[:-1]])
        self.start = np.array([seg.start_s for seg in segments], dtype=np.float64)
        self.end = np.array(end, dtype=np.float64)
        self.first, self.pieces = np.array(first), np.array(pieces)
        self.at = at
        self.at_all = np.array([x for row in at for x in row], dtype=np.float64)
        self.in_order = bool(np.all(self.at_all[1:] >= self.at_all[:-1]))
        self.t0, self.p, self.v, self.a, self.j = (
            np.array(x, dtype=np.float64) for x in (t0, p, v, a, j)
        )
        self.q_from = np.array(q_from, dtype=np.float64).reshape(-1, 4)
        self.delta = np.array(delta, dtype=np.float64).reshape(-1, 4)

    def padded_starts(self) -> FloatArray:
        """Per segment its pieces' starts on the cycle's clock, padded with inf (nseg, widest)
        (only plans whose pieces are out of time order need them)."""
        out = np.full((len(self.at), max(len(x) for x in self.at)), np.inf)
        for k, x in enumerate(self.at):
            out[k, : len(x)] = x
        return out
