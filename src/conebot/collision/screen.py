"""The contact check's screen: the same report as evaluating every grid sample, for a
fraction of the work.

Every ``SCREEN_STRIDE``-th grid sample is evaluated (:class:`GridSamples`), and a bracket between
two of them is skipped, for one pair, when a bound over the whole bracket shows that none of
its samples could be the minimum, be inside an interval, or open a bisection
(:func:`screen`: the bracket bound sums per-shape speed bounds, tighter than the check's,
interval by interval, so a dwell costs nothing). The report of
:func:`~conebot.collision.contacts.check_collisions` — verdict, intervals, minimum, its time
and pair — is the full evaluation's, bit for bit; only ``evaluations`` drops.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from conebot._validate import FloatArray
from conebot.collision.pairs import Pair, bounded_distances
from conebot.model.cell import Cell
from conebot.model.shapes import MovingSphere
from conebot.trajectory.plan import Plan

SCREEN_STRIDE = 8
"""Grid samples per bracket of the screen (see the module docstring)."""
SCREEN_SLACK_M = 1e-9
"""Round-off allowance of the screen's inequalities [m]."""


class GridSamples:
    """A plan's sample grid, its pairs evaluated piece by piece (the contact check's screen).

    Attributes:
        q: The configurations at the grid times evaluated (n, 4) [rad].
        D: Bounded distances (:func:`~conebot.collision.pairs.bounded_distances`) where
            ``have`` (n, P) [m].
        approx: Where they are broad-phase lower bounds (n, P).
        have: Where they are evaluated (n, P).
        have_row: The grid samples where any pair is (n,).
    """

    def __init__(
        self,
        plan: Plan,
        cell: Cell,
        pairs: Sequence[Pair],
        obstacles: Sequence[MovingSphere],
        t: FloatArray,
        cutoff: float,
    ) -> None:
        self.cell, self.pairs, self.obstacles = cell, pairs, obstacles
        self.t, self.cutoff = t, cutoff
        self.plan = plan
        self.q = np.zeros((len(t), 4))
        self.D = np.zeros((len(t), len(pairs)))
        self.approx = np.zeros((len(t), len(pairs)), dtype=bool)
        self.have = np.zeros((len(t), len(pairs)), dtype=bool)
        self.have_row = np.zeros(len(t), dtype=bool)

    def fill(self, idx: np.ndarray, wanted: np.ndarray | None = None) -> int:
        """Evaluate the pairs wanted (len(idx), P; default all) at new grid samples idx (the
        cheap pairs at all of them); returns the evaluations."""
        if not idx.size:
            return 0
        q = self.q[idx] = self.plan.positions(self.t[idx])
        d, approx, valid = bounded_distances(
            self.cell, self.pairs, self.obstacles, self.t[idx], q, self.cutoff, wanted
        )
        self.D[idx], self.approx[idx], self.have[idx] = d, approx, valid
        self.have_row[idx] = True
        return int(np.count_nonzero(valid))


def screen(
    s: GridSamples,
    needed: FloatArray,
    coarse: np.ndarray,
    ask: FloatArray,
    travel: FloatArray,
    relaxed: bool,
) -> int:
    """Evaluate the grid where the old full evaluation could matter; returns the evaluations.

    Every ``SCREEN_STRIDE``-th sample (and the anchors) is evaluated first. Between two such
    samples l < r (a bracket, every sample in it sharing one obstacle state) each pair's
    distance obeys d(t) ≥ d_l − W(t_l, t) and d(t) ≥ d_r − W(t, t_r), with W the sum of
    L_k·h_k over the grid intervals between (L_k a Lipschitz bound on interval k, h_k its
    width; the part of one interval for its part, plus the size of any jump of q in (t_l, t_r],
    :func:`~conebot.collision.discontinuities.jump_travel`), so d(t) ≥ (d_l + d_r − W(t_l, t_r)) / 2
    =: b (the same argument as for one grid interval). A bracket's inner samples are skipped
    for a pair when both

    * b > m + slack, with m the smallest exact distance among the first samples (an upper
      bound on the reported minimum): no skipped sample can be, or tie, the minimum; and
    * min(b, cutoff) − max need > ask/2 + slack, ask ≥ L_k·h_k for the bracket's grid
      intervals k with the certificate's own bounds L_k: every skipped value (exact, or a
      broad-phase bound above the cutoff) exceeds its need by more than L·h/2, so the grid
      interval it bounds is certified, exactly as the full evaluation would have certified it,
      and it lies in no reported interval. (b > need alone certifies the bracket and keeps
      the report; the margin keeps the bisection, and so the work, the old one's too.)

    A pair is evaluated at the inner samples of every bracket it does not skip (and cheap
    pairs wherever any is), so for each pair a grid interval (never straddling two brackets)
    either has both ends evaluated or is certified; and a skipped bracket's ends are
    evaluated, at least one outside every interval (both where d is continuous; the side a
    sphere is absent on where it appears or vanishes), which keeps two intervals apart.
    """
    n_pairs = needed.shape[1]
    evaluations = s.fill(coarse)
    if len(coarse) < 2 or not n_pairs:
        return evaluations
    lo, hi = coarse[:-1], coarse[1:]
    b = (s.D[lo] + s.D[hi] - travel) / 2
    exact = np.where(s.approx[coarse], np.inf, s.D[coarse])
    best = float(np.min(exact))
    if relaxed:  # the need changes along the plan
        need_max = np.maximum(np.maximum.reduceat(needed, lo, axis=0), needed[hi])
    else:
        need_max = needed[:1]
    margin = ask / 2 + SCREEN_SLACK_M
    skip = (b > best + SCREEN_SLACK_M) & (np.minimum(b, s.cutoff) - need_max > margin)
    fine = ~skip
    some = np.flatnonzero(fine.any(axis=1))  # brackets some pair does not skip
    if not some.size:
        return evaluations
    inner = hi[some] - lo[some] - 1  # their inner samples, in order
    bracket = np.repeat(some, inner)
    idx = lo[bracket] + 1 + np.arange(bracket.size) - np.repeat(np.cumsum(inner) - inner, inner)
    evaluations += s.fill(idx, fine[bracket])
    return evaluations
