"""Numerical level-cone IK: Levenberg–Marquardt (single and batched) and the paper's method.

The task is square: the TCP position and the link-4 pitch (4 equations, 4 unknowns), so LM
converges to machine precision wherever the target is reachable. The paper's method
(position-only pseudo-inverse steps, then q4 overwritten) is kept as ``method="paper"`` to
show, honestly, that it fails; :mod:`conebot.paper` reproduces its printed run on its own
(mistaken) models with the same loop. Failure convention: see :mod:`conebot.ik.solution`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.errors import InputError
from conebot.ik.solution import IkSolution, verified
from conebot.model.arm import Arm
from conebot.model.kinematics import jacobian, tcp_position
from conebot.model.planar import cos_sin, cos_sin_scalar, pitch, tail_sums, wrap_angle

LM_TOL_M = 1e-10
"""Default LM tolerance on the position error itself [m] (and on the pitch error [rad])."""
LM_MAX_ITERATIONS = 30
"""LM iterations per search before a restart."""
LM_MAX_SEARCHES = 20
"""LM searches (the first from q0, then seeded random restarts)."""
LM_ERROR_WEIGHT = 0.2
"""Sugihara's error weight W_E = w·I: damping λ = ½·eᵀW_E·e + bias = 0.1‖e‖² + bias."""
LM_DAMPING_BIAS = 1e-9
"""Small bias in the damping, keeping the step defined at singularities."""
PAPER_THRESHOLD_M = 0.1
"""The paper's stopping threshold on ‖e‖ [m]."""
PAPER_STALL_LIMIT = 100
PAPER_MAX_ITERATIONS = 10_000
"""Safety cap for the paper's loop (its stall counter alone may never fire)."""

Method = Literal["lm", "paper"]
METHODS: tuple[Method, ...] = ("lm", "paper")


@dataclass(frozen=True, slots=True)
class IkNumericBatch:
    """Batched LM results for targets of shape (...,), FK-verified.

    Attributes:
        q: Final configurations (..., 4) [rad], wrapped.
        converged: (...,) both errors within the tolerance.
        iterations: (...,) LM iterations used, over all searches.
        position_error_m: (...,) ‖fk(q) − p‖ [m].
        pitch_error_rad: (...,) |pitch of link 4| [rad].
    """

    q: FloatArray
    converged: np.ndarray
    iterations: np.ndarray
    position_error_m: FloatArray
    pitch_error_rad: FloatArray


def _solve_spd(a: list[list[FloatArray]], b: list[FloatArray]) -> list[FloatArray]:
    """Solve a x = b for a batch of small SPD systems given as nested lists of (n,) columns.

    An unrolled Cholesky factorisation: several times faster than ``np.linalg.solve`` on
    stacks of tiny matrices. LM's JᵀJ + λI with λ > 0 is SPD.
    """
    m = len(b)
    L: list[list[FloatArray]] = [[] for _ in range(m)]
    for i in range(m):
        for j in range(i + 1):
            acc = a[i][j]
            for k in range(j):
                acc = acc - L[i][k] * L[j][k]
            L[i].append(np.sqrt(acc) if i == j else acc / L[j][j])
    y: list[FloatArray] = []
    for i in range(m):
        acc = b[i]
        for k in range(i):
            acc = acc - L[i][k] * y[k]
        y.append(acc / L[i][i])
    x: list[FloatArray] = list(y)
    for i in range(m - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, m):
            acc = acc - L[k][i] * x[k]
        x[i] = acc / L[i][i]
    return x


def _lm_step(arm: Arm, q: FloatArray, p: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Residual e (n, 4) and the damped step dq (n, 4) = (JᵀJ + λI)⁻¹ Jᵀ e, structured.

    For this arm the normal equations decouple: J's first column (−s1·ρ, c1·ρ, 0, 0) is
    orthogonal to the others, (−c1·Δh_k, −s1·Δh_k, Δρ_k, 1), so JᵀJ is ρ² ⊕ a 3×3 block with
    entries Δh_k·Δh_m + Δρ_k·Δρ_m + 1. Tested against the generic dense step.
    """
    c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin(arm, q)
    rho, r34, r4, hsum, h34, h4 = tail_sums(arm, c2, s2, c3, s3, c4, s4)
    ex = p[:, 0] - c1 * rho
    ey = p[:, 1] - s1 * rho
    ez = p[:, 2] - (arm.d1 + hsum)
    ep = -wrap_angle(pitch(arm, q[:, 1], q[:, 2], q[:, 3]))
    lam = LM_ERROR_WEIGHT * 0.5 * (ex * ex + ey * ey + ez * ez + ep * ep) + LM_DAMPING_BIAS
    w = -c1 * ex - s1 * ey
    dr, dh = (rho, r34, r4), (hsum, h34, h4)
    g = [dh[k] * w + dr[k] * ez + ep for k in range(3)]
    a = [[dh[k] * dh[m] + dr[k] * dr[m] + 1.0 + (lam if k == m else 0.0) for m in range(3)]
         for k in range(3)]  # fmt: skip
    d123 = _solve_spd(a, g)
    d0 = rho * (c1 * ey - s1 * ex) / (rho * rho + lam)
    return np.stack([ex, ey, ez, ep], axis=-1), np.stack([d0, *d123], axis=-1)


def _project(arm: Arm, q: FloatArray) -> FloatArray:
    """Wrap revolute angles to (−π, π] (same pose) and clip into the position limits."""
    return np.clip(
        wrap_angle(q), np.asarray(arm.limits.position_min), np.asarray(arm.limits.position_max)
    )


def ik_numeric(
    arm: Arm,
    p: ArrayLike,
    q0: ArrayLike,
    *,
    method: Method = "lm",
    tol: float = LM_TOL_M,
    max_iterations: int = LM_MAX_ITERATIONS,
    max_searches: int = LM_MAX_SEARCHES,
    seed: int = 0,
) -> IkSolution:
    """Numerical level-cone IK from an initial guess.

    ``method="lm"`` (default): Levenberg–Marquardt on the square 4-D task (position and link-4
    pitch) with Sugihara's damping ``λ = ½·eᵀW_E·e + bias`` (W_E = 0.2·I); each iterate is
    wrapped and clipped to the joint limits; converged when ``‖p − fk(q)‖ ≤ tol`` [m]
    **and** ``|pitch| ≤ tol`` [rad] — a tolerance on the error itself, not on ½‖e‖².

    ``method="paper"``: the paper's method reproduced faithfully: position-only Newton steps
    with the pseudo-inverse of the 3×4 linear Jacobian, its 0.1 m threshold and its stall
    counter, then q4 overwritten with the paper's level formula π/2 − γ − q2 − q3. Its
    ``converged`` flag and errors are the honest FK-verified values.

    Args:
        arm: The arm.
        p: Target TCP position (3,) [m].
        q0: Initial guess (4,) [rad].
        method: ``"lm"`` or ``"paper"``.
        tol: LM tolerance [m] and [rad].
        max_iterations: LM iterations per search.
        max_searches: LM searches: the first from q0, the others from seeded random
            configurations within the limits (a search stuck at a singularity restarts).
        seed: Seed of the restart generator (results are reproducible).

    Returns:
        An :class:`IkSolution`; ``converged=False`` with the residual when the tolerance was
        not met (for an unreachable target this is always the case).

    Example:
        >>> from conebot import seed_arm
        >>> s = ik_numeric(seed_arm(), [1.2, 0.3, 1.1], [0, 0, 0, 0])
        >>> s.converged, s.position_error_m < 1e-10
        (True, True)
    """
    pa = check_array(p, 3, "p")
    qa = check_array(q0, 4, "q0")
    if pa.ndim != 1 or qa.ndim != 1:
        raise InputError(f"p must be (3,) and q0 (4,), got {pa.shape} and {qa.shape}")
    if method not in METHODS:
        raise InputError.invalid("method", method, " or ".join(map(repr, METHODS)))
    target = (float(pa[0]), float(pa[1]), float(pa[2]))
    t0 = time.perf_counter()
    if method == "paper":
        q_paper, it_paper = _paper(arm, pa, qa)
        dt = time.perf_counter() - t0
        # the paper's q is reported as it left it (not wrapped): its angles are its own
        return verified(arm, q_paper.tolist(), target, "paper", PAPER_THRESHOLD_M, it_paper, dt)
    if not (math.isfinite(tol) and tol > 0):
        raise InputError.invalid("tol", tol, "finite and > 0 [m]")
    q_lm, it_lm = _lm_single(arm, target, qa.tolist(), tol, max_iterations, max_searches, seed)
    dt = time.perf_counter() - t0
    return verified(arm, [wrap_angle(v) for v in q_lm], target, "lm", tol, it_lm, dt)


def _lm(
    arm: Arm,
    P: FloatArray,
    Q0: FloatArray,
    tol: float,
    max_iterations: int,
    max_searches: int = 1,
    seed: int = 0,
) -> tuple[FloatArray, np.ndarray]:
    """Batched LM with restarts; returns final q (N, 4) and total iteration counts (N,).

    A search that has not converged after ``max_iterations`` (typically stuck at a stretched
    elbow, where the gradient vanishes) restarts from a configuration drawn uniformly within
    the joint limits by ``numpy.random.default_rng(seed)``, up to ``max_searches`` searches.
    """
    rng = np.random.default_rng(seed)
    lo = np.asarray(arm.limits.position_min)
    hi = np.asarray(arm.limits.position_max)
    q = _project(arm, Q0.copy())
    n = q.shape[0]
    iters = np.zeros(n, dtype=np.int64)
    in_search = np.zeros(n, dtype=np.int64)
    searches = np.ones(n, dtype=np.int64)
    active = np.ones(n, dtype=bool)
    while True:
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        qa = q[idx]
        e, dq = _lm_step(arm, qa, P[idx])
        done = (np.sqrt(np.sum(e[:, :3] ** 2, axis=1)) <= tol) & (np.abs(e[:, 3]) <= tol)
        stalled = ~done & (in_search[idx] >= max_iterations)
        give_up = stalled & (searches[idx] >= max_searches)
        active[idx[done | give_up]] = False
        restart = idx[stalled & ~give_up]
        if restart.size:
            q[restart] = rng.uniform(lo, hi, (restart.size, 4))
            in_search[restart] = 0
            searches[restart] += 1
        step = ~(done | stalled)
        idx = idx[step]
        q[idx] = _project(arm, qa[step] + dq[step])
        iters[idx] += 1
        in_search[idx] += 1
    return q, iters


def _lm_single(
    arm: Arm,
    p: tuple[float, float, float],
    q0: list[float],
    tol: float,
    max_iterations: int,
    max_searches: int,
    seed: int,
) -> tuple[list[float], int]:
    """:func:`_lm` for one target in plain floats: the same iterates, ~50× less overhead.

    Same structured normal equations as :func:`_lm_step` (tested equal to the batch).
    """
    d1 = arm.d1
    lo, hi = arm.limits.position_min, arm.limits.position_max
    px, py, pz = p
    q = [min(max(wrap_angle(v), lo[j]), hi[j]) for j, v in enumerate(q0)]
    rng: np.random.Generator | None = None
    iters = in_search = 0
    searches = 1
    sqrt = math.sqrt
    while True:
        q1, q2, q3, q4 = q
        c1, s1, c2, s2, c3, s3, c4, s4 = cos_sin_scalar(arm, q1, q2, q3, q4)
        rho, r34, r4, hs, h34, h4 = tail_sums(arm, c2, s2, c3, s3, c4, s4)
        ex, ey, ez = px - c1 * rho, py - s1 * rho, pz - d1 - hs
        ep = -wrap_angle(pitch(arm, q2, q3, q4))
        if sqrt(ex * ex + ey * ey + ez * ez) <= tol and abs(ep) <= tol:
            return q, iters
        if in_search >= max_iterations:
            if searches >= max_searches:
                return q, iters
            if rng is None:
                rng = np.random.default_rng(seed)
            q = rng.uniform(lo, hi).tolist()
            in_search = 0
            searches += 1
            continue
        lam = LM_ERROR_WEIGHT * 0.5 * (ex * ex + ey * ey + ez * ez + ep * ep) + LM_DAMPING_BIAS
        w = -c1 * ex - s1 * ey
        # 3×3 SPD block [[A, B, C], [B, D, E], [C, E, F]] by Cholesky
        g1, g2, g3 = hs * w + rho * ez + ep, h34 * w + r34 * ez + ep, h4 * w + r4 * ez + ep
        A = hs * hs + rho * rho + 1.0 + lam
        B = hs * h34 + rho * r34 + 1.0
        C = hs * h4 + rho * r4 + 1.0
        D = h34 * h34 + r34 * r34 + 1.0 + lam
        E = h34 * h4 + r34 * r4 + 1.0
        F = h4 * h4 + r4 * r4 + 1.0 + lam
        l11 = sqrt(A)
        l21, l31 = B / l11, C / l11
        l22 = sqrt(D - l21 * l21)
        l32 = (E - l31 * l21) / l22
        l33 = sqrt(F - l31 * l31 - l32 * l32)
        y1 = g1 / l11
        y2 = (g2 - l21 * y1) / l22
        y3 = (g3 - l31 * y1 - l32 * y2) / l33
        x3 = y3 / l33
        x2 = (y2 - l32 * x3) / l22
        x1 = (y1 - l21 * x2 - l31 * x3) / l11
        d0 = rho * (c1 * ey - s1 * ex) / (rho * rho + lam)
        q = [
            min(max(wrap_angle(q1 + d0), lo[0]), hi[0]),
            min(max(wrap_angle(q2 + x1), lo[1]), hi[1]),
            min(max(wrap_angle(q3 + x2), lo[2]), hi[2]),
            min(max(wrap_angle(q4 + x3), lo[3]), hi[3]),
        ]
        iters += 1
        in_search += 1


def ik_numeric_batch(
    arm: Arm,
    P: ArrayLike,
    Q0: ArrayLike,
    *,
    tol: float = LM_TOL_M,
    max_iterations: int = LM_MAX_ITERATIONS,
    max_searches: int = LM_MAX_SEARCHES,
    seed: int = 0,
) -> IkNumericBatch:
    """Vectorised LM across targets: the batch twin of :func:`ik_numeric` (``method="lm"``).

    Args:
        arm: The arm.
        P: Targets (..., 3) [m].
        Q0: Initial guesses, broadcastable to (..., 4) [rad].
        tol: Tolerance on position [m] and pitch [rad] errors.
        max_iterations: Iterations per search.
        max_searches: Searches per target (see :func:`ik_numeric`).
        seed: Seed of the restart generator.

    Returns:
        An :class:`IkNumericBatch`; ``converged`` is FK-verified.

    Example:
        >>> from conebot import seed_arm
        >>> r = ik_numeric_batch(seed_arm(), [[1.2, 0.3, 1.1], [0.5, 0.2, 1.3]], [0, 0, 0, 0])
        >>> r.converged.tolist()
        [True, True]
    """
    Pa = check_array(P, 3, "P")
    Qa = check_array(Q0, 4, "Q0")
    if not (math.isfinite(tol) and tol > 0):
        raise InputError.invalid("tol", tol, "finite and > 0 [m]")
    lead = Pa.shape[:-1]
    try:
        Qb = np.broadcast_to(Qa, (*lead, 4)).reshape(-1, 4).copy()
    except ValueError:
        raise InputError(f"Q0 of shape {Qa.shape} does not broadcast to {(*lead, 4)}") from None
    flat = Pa.reshape(-1, 3)
    q, it = _lm(arm, flat, Qb, tol, max_iterations, max_searches, seed)
    q = wrap_angle(q)
    perr = np.linalg.norm(tcp_position(arm, q) - flat, axis=1)
    perr_pitch = np.abs(wrap_angle(pitch(arm, q[:, 1], q[:, 2], q[:, 3])))
    conv = (perr <= tol) & (perr_pitch <= tol)
    return IkNumericBatch(q.reshape(*lead, 4), conv.reshape(lead), it.reshape(lead),
                          perr.reshape(lead), perr_pitch.reshape(lead))  # fmt: skip


def paper_loop(
    position: Callable[[FloatArray], FloatArray],
    linear_jacobian: Callable[[FloatArray], FloatArray],
    p: FloatArray,
    q0: FloatArray,
) -> tuple[FloatArray, float, int]:
    """The paper's numerical IK loop, on any FK and Jacobian.

    Newton steps ``q += pinv(J_v(q)) · e`` on the position error only, until ‖e‖ ≤ 0.1 m or
    the stall counter passes 100 (it counts iterations whose error changes by < 1 mm and
    resets on a new best). Returns the final q, the best ‖e‖ seen (what the paper prints) and
    the iteration count. q4 is *not* overwritten here.
    """
    q = q0.copy()
    err = p - position(q)
    best = float(np.linalg.norm(err))
    count = 1
    i = 0
    while float(np.linalg.norm(err)) > PAPER_THRESHOLD_M and i < PAPER_MAX_ITERATIONS:
        i += 1
        q = q + np.linalg.pinv(linear_jacobian(q)) @ err
        err = p - position(q)
        norm = float(np.linalg.norm(err))
        if abs(norm - best) < 0.001:
            count += 1
        if norm < best:
            best = norm
            count = 1
        if count > PAPER_STALL_LIMIT:
            break
    return q, best, i


def paper_level_q4(gamma: float, q2: float, q3: float) -> float:
    """The paper's level-cone formula π/2 − γ − q2 − q3 (right only for γ = π/4; error 1)."""
    return math.pi / 2 - (q2 + gamma + q3)


def _paper(arm: Arm, p: FloatArray, q0: FloatArray) -> tuple[FloatArray, int]:
    """The paper's method on the real arm: its loop, then its q4 overwrite."""
    q, _, it = paper_loop(lambda q: tcp_position(arm, q), lambda q: jacobian(arm, q)[:3, :], p, q0)
    q = q.copy()
    q[3] = paper_level_q4(arm.gamma, float(q[1]), float(q[2]))
    return q, it
