"""Numerical level-cone IK: Levenberg–Marquardt (single and batched) and the paper's method.

The task is square: the TCP position and the link-4 pitch (4 equations, 4 unknowns), so LM
converges to machine precision wherever the target is reachable. The paper's method
(position-only pseudo-inverse steps, then q4 overwritten) is kept as ``method="paper"`` to
show, honestly, that it fails; :mod:`conebot.paper` reproduces its printed run on its own
(mistaken) models with the same loop. Failure convention: see :mod:`conebot.ik.solution`.
"""

from __future__ import annotations

import functools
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
from conebot.model._jit import c_array, kernel
from conebot.model.arm import Arm
from conebot.model.kinematics import jacobian, tcp_position
from conebot.model.planar import wrap_angle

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


@kernel
def _lm(
    P: FloatArray,
    Q0: FloatArray,
    geo: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    restarts: FloatArray,
    tol: float,
    max_iterations: int,
    Q: FloatArray,
    iters: np.ndarray,
    errors: FloatArray,
) -> None:  # pragma: no cover - compiled by numba (coverage cannot see inside)
    """LM with restarts, target by target: fills Q (n, 4), iters (n,) (all searches) and
    errors (n, 2): the position [m] and |pitch| [rad] errors of FK at the final iterate.

    Each target runs the same scalar iteration: the residual (position, pitch), Sugihara's
    damping, the structured normal equations — J's first column (−s1·ρ, c1·ρ, 0, 0) is
    orthogonal to the others (−c1·Δh_k, −s1·Δh_k, Δρ_k, 1), so JᵀJ + λI is (ρ² + λ) ⊕ a 3×3
    SPD block, solved by an unrolled Cholesky — then the iterate wrapped and clipped to the
    limits. A search stalled after ``max_iterations`` restarts from ``restarts[k]`` (the k-th
    restart of every target is the same configuration, so a target's result does not depend
    on the batch around it); there are ``len(restarts) + 1`` searches. geo = (d1, a2, a3, a4, γ).
    """
    d1, a2, a3, a4, gamma = geo[0], geo[1], geo[2], geo[3], geo[4]
    pi, two_pi = math.pi, 2.0 * math.pi
    q = np.empty(4)
    for n in range(P.shape[0]):
        px, py, pz = P[n, 0], P[n, 1], P[n, 2]
        for j in range(4):
            w = Q0[n, j]
            if not -pi < w <= pi:  # planar.wrap_angle
                w = w - two_pi * np.rint(w / two_pi)
                w = w + two_pi if w <= -pi else w
            q[j] = min(max(w, lo[j]), hi[j])
        it = in_search = 0
        searches = 1
        while True:
            q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
            p3 = q2 + q3 - gamma  # planar.cos_sin_scalar and tail_sums
            p4 = p3 + q4
            c1, s1 = math.cos(q1), math.sin(q1)
            c2, s2 = -math.sin(q2), math.cos(q2)
            c3, s3, c4, s4 = math.cos(p3), math.sin(p3), math.cos(p4), math.sin(p4)
            r4, h4 = a4 * c4, a4 * s4
            r34, h34 = a3 * c3 + r4, a3 * s3 + h4
            rho, hs = a2 * c2 + r34, a2 * s2 + h34
            ex, ey, ez = px - c1 * rho, py - s1 * rho, pz - d1 - hs
            ep = q2 + q3 + q4 - gamma  # planar.pitch, wrapped
            if not -pi < ep <= pi:
                ep = ep - two_pi * np.rint(ep / two_pi)
                ep = ep + two_pi if ep <= -pi else ep
            ep = -ep
            if math.sqrt(ex * ex + ey * ey + ez * ez) <= tol and abs(ep) <= tol:
                break
            if in_search >= max_iterations:
                if searches > restarts.shape[0]:
                    break
                for j in range(4):
                    q[j] = restarts[searches - 1, j]
                in_search = 0
                searches += 1
                continue
            lam = LM_ERROR_WEIGHT * 0.5 * (ex * ex + ey * ey + ez * ez + ep * ep) + LM_DAMPING_BIAS
            w = -c1 * ex - s1 * ey
            g1, g2, g3 = hs * w + rho * ez + ep, h34 * w + r34 * ez + ep, h4 * w + r4 * ez + ep
            A = hs * hs + rho * rho + 1.0 + lam
            B = hs * h34 + rho * r34 + 1.0
            C = hs * h4 + rho * r4 + 1.0
            D = h34 * h34 + r34 * r34 + 1.0 + lam
            E = h34 * h4 + r34 * r4 + 1.0
            F = h4 * h4 + r4 * r4 + 1.0 + lam
            l11 = math.sqrt(A)
            l21, l31 = B / l11, C / l11
            l22 = math.sqrt(D - l21 * l21)
            l32 = (E - l31 * l21) / l22
            l33 = math.sqrt(F - l31 * l31 - l32 * l32)
            y1 = g1 / l11
            y2 = (g2 - l21 * y1) / l22
            y3 = (g3 - l31 * y1 - l32 * y2) / l33
            x3 = y3 / l33
            x2 = (y2 - l32 * x3) / l22
            x1 = (y1 - l21 * x2 - l31 * x3) / l11
            d0 = rho * (c1 * ey - s1 * ex) / (rho * rho + lam)
            q[0], q[1], q[2], q[3] = q1 + d0, q2 + x1, q3 + x2, q4 + x3
            for j in range(4):
                w = q[j]
                if not -pi < w <= pi:
                    w = w - two_pi * np.rint(w / two_pi)
                    w = w + two_pi if w <= -pi else w
                q[j] = min(max(w, lo[j]), hi[j])
            it += 1
            in_search += 1
        for j in range(4):
            Q[n, j] = q[j]
        iters[n] = it
        # FK of the final q as solution.verified computes it (the same bits as a single solve)
        fx, fy, fz = c1 * rho - px, s1 * rho - py, d1 + hs - pz
        errors[n, 0], errors[n, 1] = math.sqrt(fx * fx + fy * fy + fz * fz), abs(ep)


@functools.lru_cache(maxsize=32)
def _restarts(seed: int, lo: tuple[float, ...], hi: tuple[float, ...], count: int) -> FloatArray:
    """The restart configurations (count, 4), uniform within the limits, from the seed."""
    out: FloatArray = np.random.default_rng(seed).uniform(lo, hi, (count, 4))
    return out  # private: the kernel only reads it


def _solve(
    arm: Arm,
    P: FloatArray,
    Q0: FloatArray,
    tol: float,
    max_iterations: int,
    max_searches: int,
    seed: int,
) -> tuple[FloatArray, np.ndarray, FloatArray]:
    """The LM kernel for targets P (n, 3) from Q0 (n, 4): q (n, 4), iterations, errors (n, 2)."""
    lim = arm.limits
    lo, hi = tuple(lim.position_min), tuple(lim.position_max)
    restarts = _restarts(seed, lo, hi, max(max_searches - 1, 0))
    Q = np.empty((P.shape[0], 4))
    iters = np.empty(P.shape[0], dtype=np.int64)
    errors = np.empty((P.shape[0], 2))
    _lm(
        c_array(P),
        c_array(Q0),
        _geometry(arm),
        np.array(lo),
        np.array(hi),
        restarts,
        float(tol),
        int(max_iterations),
        Q,
        iters,
        errors,
    )
    return Q, iters, errors


@functools.lru_cache(maxsize=32)
def _geometry(arm: Arm) -> FloatArray:
    """The kernel's (d1, a2, a3, a4, γ), built once per arm."""
    return np.array([arm.d1, arm.a2, arm.a3, arm.a4, arm.gamma])  # private, read only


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
    q_lm, it_lm, _ = _solve(arm, pa[None], qa[None], tol, max_iterations, max_searches, seed)
    dt = time.perf_counter() - t0
    return verified(
        arm, [wrap_angle(v) for v in q_lm[0].tolist()], target, "lm", tol, int(it_lm[0]), dt
    )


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
    q, it, err = _solve(arm, flat, Qb, tol, max_iterations, max_searches, seed)
    q = wrap_angle(q)
    perr, perr_pitch = err[:, 0], err[:, 1]
    conv = (perr <= tol) & (perr_pitch <= tol)
    return IkNumericBatch(
        q.reshape(*lead, 4),
        conv.reshape(lead),
        it.reshape(lead),
        perr.reshape(lead),
        perr_pitch.reshape(lead),
    )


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
