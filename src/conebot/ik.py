"""Inverse kinematics of the level-cone task: every closed-form branch, and numerical solvers.

The task is always the level cone: put the TCP at p = (x, y, z) with link 4 horizontal
(4 equations, 4 unknowns).

**Closed form.** With link 4 level, the TCP is ``(c1·ρ, s1·ρ, z)`` where ``ρ = ρ3 + a4``, so the
wrist centre (origin of frame 3) sits ``a4`` before the TCP along the radial direction.
``q1 = atan2(y, x)`` (*front*, ρ = +R) or ``q1 + π`` (*back*, reaching over the base, ρ = −R).
The wrist relative to joint 2 is then ``(u, v) = (ρ − a4, z − d1)`` and links 2–3 are a planar
2R chain with elbow angle ``e = q3 − π/2 − γ``:
``tan²(e/2) = ((a2 + a3)² − D²) / (D² − (a2 − a3)²)``, with D = |(u, v)|. Both factors are
formed as products of sums and differences, so nothing cancels near the stretched or folded
elbow (``acos`` of the cosine law loses ~1e-11 m there). Up to four solutions.

**Failure convention.** The closed form *proves* reachability, so :func:`ik` raises
:class:`~conebot.errors.UnreachableError` with the distance outside the workspace. Numerical
solvers cannot prove anything: :func:`ik_numeric` always returns an :class:`IkSolution`, with
``converged=False`` and the FK-verified residual when it did not meet its tolerance. No
solver ever reports ``converged=True`` unless the FK-verified errors are within tolerance.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.arm import Arm
from conebot.errors import InputError, UnreachableError
from conebot.kinematics import CHUNK, _planar, jacobian, tcp_position, wrap_angle

BRANCHES: tuple[str, ...] = (
    "front-elbow-up",
    "front-elbow-down",
    "back-elbow-up",
    "back-elbow-down",
)
"""Closed-form branch names, in the order of :func:`ik_batch`'s second axis."""

HALF_PI = 0.5 * math.pi
TWO_PI = 2.0 * math.pi
REACH_TOL_M = 1e-12
"""A wrist this close [m] outside the annulus is treated as on its boundary (round-off)."""
BASE_AXIS_TOL_M = 1e-12
"""A target this close [m] to the base axis has an undefined q1 (taken from q_ref or 0)."""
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


class IkSolution(NamedTuple):
    """One IK solution, verified by forward kinematics.

    Attributes:
        q: Joint angles [rad], shape (4,), wrapped to (−π, π].
        branch: Closed-form branch name, or the numerical method's name.
        within_limits: Whether q lies within the arm's position limits.
        position_error_m: ‖fk(q) − p‖ [m].
        pitch_error_rad: |pitch of link 4| [rad] (0 means level).
        converged: Whether the errors are within the solver's tolerance.
        iterations: Solver iterations (0 for the closed form).
        time_s: Wall time of the solve [s].
        note: Anything the user should know (e.g. q1 taken from q_ref on the base axis).
    """

    q: FloatArray
    branch: str
    within_limits: bool
    position_error_m: float
    pitch_error_rad: float
    converged: bool = True
    iterations: int = 0
    time_s: float = 0.0
    note: str = ""


def _fk_point(arm: Arm, q1: float, q2: float, q3: float, q4: float) -> tuple[float, ...]:
    """TCP position and link-4 pitch from plain floats (no numpy: fast single calls)."""
    p3 = q2 + q3 - arm.gamma
    p4 = p3 + q4
    rho = -arm.a2 * math.sin(q2) + arm.a3 * math.cos(p3) + arm.a4 * math.cos(p4)
    h = arm.d1 + arm.a2 * math.cos(q2) + arm.a3 * math.sin(p3) + arm.a4 * math.sin(p4)
    return math.cos(q1) * rho, math.sin(q1) * rho, h, p4


def _wrap(x: float) -> float:
    """Wrap one angle to (−π, π] (fast path for the common in-range case)."""
    if -math.pi < x <= math.pi:
        return x
    w = x - TWO_PI * round(x / TWO_PI)
    return w + TWO_PI if w <= -math.pi else w


def workspace_excess(arm: Arm, p: ArrayLike) -> FloatArray:
    """Euclidean distance [m] from p (..., 3) to the level-cone workspace; 0 inside.

    The workspace is rotationally symmetric about the base axis; in a meridian plane with
    signed radius it is the union of two annuli (front and back) of radii |a2 − a3| and
    a2 + a3 centred at (±a4, d1), so the distance to it is exact.
    """
    pa = check_array(p, 3, "p")
    R = np.hypot(pa[..., 0], pa[..., 1])
    v = pa[..., 2] - arm.d1
    lo, hi = abs(arm.a2 - arm.a3), arm.a2 + arm.a3
    out = np.full(R.shape, np.inf)
    for u in (R - arm.a4, -R - arm.a4):
        D = np.hypot(u, v)
        out = np.minimum(out, np.maximum(np.maximum(D - hi, lo - D), 0.0))
    return out


def _elbow(arm: Arm, D: float) -> float | None:
    """Non-negative elbow magnitude |e| for wrist distance D, or None when out of reach."""
    a2, a3 = arm.a2, arm.a3
    outer = (a2 + a3 - D) * (a2 + a3 + D)
    inner = (D - abs(a2 - a3)) * (D + abs(a2 - a3))
    if outer < 0:
        if D - (a2 + a3) > REACH_TOL_M:
            return None
        outer = 0.0
    if inner < 0:
        if abs(a2 - a3) - D > REACH_TOL_M:
            return None
        inner = 0.0
    if outer == 0.0 and inner == 0.0:  # a2 = a3 and D = 0: wrist on joint 2, any φ2 works
        return math.pi
    return 2.0 * math.atan2(math.sqrt(outer), math.sqrt(inner))


def ik(arm: Arm, p: ArrayLike, *, q_ref: ArrayLike | None = None) -> tuple[IkSolution, ...]:
    """All closed-form level-cone solutions for the TCP position p.

    Args:
        arm: The arm.
        p: TCP position (3,) [m].
        q_ref: Optional reference configuration (4,) [rad]; solutions are sorted by wrapped
            distance to it, and it supplies q1 when p is on the base axis.

    Returns:
        Up to four solutions (fewer where the elbow is stretched or folded and branches
        coincide), each FK-verified. Sorted by distance to ``q_ref`` if given, else in
        :data:`BRANCHES` order.

    Raises:
        InputError: If p or q_ref is malformed or not finite.
        UnreachableError: If p is outside the workspace; the message says by how far.

    Example:
        >>> from conebot import seed_arm
        >>> sols = ik(seed_arm(), [0.5, 0.2, 1.3])
        >>> [s.branch for s in sols]
        ['front-elbow-up', 'front-elbow-down', 'back-elbow-up', 'back-elbow-down']
        >>> max(s.position_error_m for s in sols) < 1e-12
        True
    """
    t0 = time.perf_counter()
    pa = check_array(p, 3, "p")
    if pa.ndim != 1:
        raise InputError(f"p must have shape (3,), got {pa.shape}; use ik_batch for batches")
    ref = None
    if q_ref is not None:
        ref = check_array(q_ref, 4, "q_ref")
        if ref.ndim != 1:
            raise InputError(f"q_ref must have shape (4,), got {ref.shape}")
    x, y, z = pa.tolist()
    R = math.hypot(x, y)
    note = ""
    if R <= BASE_AXIS_TOL_M:
        q1 = float(ref[0]) if ref is not None else 0.0
        note = f"on the base axis: q1 is undefined, taken as {q1:.6g} rad from " + (
            "q_ref" if ref is not None else "the default 0"
        )
    else:
        q1 = math.atan2(y, x)
    v = z - arm.d1
    raw: list[tuple[str, float, float, float, float]] = []
    for side, base, rho in (("front", q1, R), ("back", q1 + math.pi, -R)):
        u = rho - arm.a4
        emag = _elbow(arm, math.hypot(u, v))
        if emag is None:
            continue
        at = math.atan2(v, u)
        for elbow in ("up", "down"):
            # e < 0 puts the elbow above the shoulder-wrist line when the wrist is in front
            # of joint 2 (u ≥ 0); behind it the sign flips.
            e = -emag if (elbow == "up") == (u >= 0) else emag
            q2 = at - math.atan2(arm.a3 * math.sin(e), arm.a2 + arm.a3 * math.cos(e)) - HALF_PI
            q3 = e + HALF_PI + arm.gamma
            raw.append(
                (f"{side}-elbow-{elbow}", _wrap(base), _wrap(q2), _wrap(q3),
                 _wrap(arm.gamma - q2 - q3))
            )  # fmt: skip
    if not raw:
        excess = float(workspace_excess(arm, pa))
        raise UnreachableError(
            f"target p = ({x:.6g}, {y:.6g}, {z:.6g}) m is outside the level-cone workspace of arm "
            f"'{arm.name}' by {excess:.6g} m (wrist must lie between {abs(arm.a2 - arm.a3):.6g} "
            f"and {arm.a2 + arm.a3:.6g} m from joint 2)"
        )
    Q = np.array([r[1:] for r in raw])
    Q.flags.writeable = False
    lim = arm.limits
    within = [
        all(
            lo <= qi <= hi
            for qi, lo, hi in zip(r[1:], lim.position_min, lim.position_max, strict=True)
        )
        for r in raw
    ]
    checks = [_fk_point(arm, *r[1:]) for r in raw]
    dt = time.perf_counter() - t0
    sols = [
        IkSolution(
            Q[k],
            raw[k][0],
            within[k],
            math.sqrt((fx - x) ** 2 + (fy - y) ** 2 + (fz - z) ** 2),
            abs(_wrap(pitch)),
            True,
            0,
            dt,
            note,
        )
        for k, (fx, fy, fz, pitch) in enumerate(checks)
    ]
    if ref is not None:
        sols.sort(key=lambda s: float(np.linalg.norm(wrap_angle(s.q - ref))))
    return tuple(sols)


@dataclass(frozen=True, slots=True)
class IkBatch:
    """Closed-form solutions for a batch of targets.

    Attributes:
        q: Solutions of shape (N, 4, 4): target, branch (:data:`BRANCHES` order), joint [rad].
            Entries of invalid branches are NaN.
        valid: Mask (N, 4): the branch exists (target reachable by it).
        within_limits: Mask (N, 4): valid and within the position limits.
        position_error_m: (N, 4) FK-verified position errors (NaN where invalid).
        pitch_error_rad: (N, 4) FK-verified pitch errors (NaN where invalid).
    """

    q: FloatArray
    valid: np.ndarray
    within_limits: np.ndarray
    position_error_m: FloatArray
    pitch_error_rad: FloatArray


def _ik_batch_into(
    arm: Arm, P: FloatArray, Q: FloatArray, valid: np.ndarray, within: np.ndarray
) -> None:
    """Closed form for a chunk: fills Q (n, 4, 4), valid (n, 4) and within (n, 4).

    No sin/cos (numpy's float64 sin/cos are not vectorised): with so = √((a2+a3)² − D²) and
    si = √(D² − (a2−a3)²), the elbow is |e| = 2·atan2(so, si), and cos|e|, sin|e| follow
    rationally from the half-angle tangent so/si. ``hypot`` is avoided for the same reason.
    """
    x, y, z = P[:, 0], P[:, 1], P[:, 2]
    R = np.sqrt(x * x + y * y)
    q1 = np.where(R > BASE_AXIS_TOL_M, np.arctan2(y, x), 0.0)
    v = z - arm.d1
    a2, a3, g = arm.a2, arm.a3, arm.gamma
    lo, hi = abs(a2 - a3), a2 + a3
    qmin, qmax = arm.limits.position_min, arm.limits.position_max
    buf = np.empty((4, 4, P.shape[0]))  # branch, joint, target: contiguous rows

    def in_limits(values: FloatArray, j: int) -> np.ndarray:
        return (values >= qmin[j]) & (values <= qmax[j])

    for k, (base, rho) in enumerate(((q1, R), (q1 + np.pi, -R))):
        u = rho - arm.a4
        D2 = u * u + v * v
        D = np.sqrt(D2)
        ok = (D - hi <= REACH_TOL_M) & (lo - D <= REACH_TOL_M)
        so2 = np.maximum((hi - D) * (hi + D), 0.0)
        si2 = np.maximum((D - lo) * (D + lo), 0.0)
        so, si = np.sqrt(so2), np.sqrt(si2)
        s2 = so2 + si2  # = 4·a2·a3 (exactly, up to round-off), never 0 for a2, a3 > 0
        emag = 2.0 * np.arctan2(so, si)
        cos_e = (si2 - so2) / s2
        sin_e = 2.0 * so * si / s2
        beta = np.arctan2(a3 * sin_e, a2 + a3 * cos_e)  # for |e|; negate for −|e|
        at = np.arctan2(v, u) - HALF_PI
        base_w = wrap_angle(base)
        ok_base = ok & in_limits(base_w, 0)
        front = u >= 0
        for j, up in enumerate((True, False)):
            sign = np.where(front == up, -1.0, 1.0)  # e = sign·|e|
            q2 = at - sign * beta
            q3 = sign * emag + (HALF_PI + g)
            col = 2 * k + j
            b = buf[col]
            b[0] = base_w
            b[1] = wrap_angle(q2)
            b[2] = wrap_angle(q3)
            b[3] = wrap_angle(g - q2 - q3)
            valid[:, col] = ok
            within[:, col] = ok_base & in_limits(b[1], 1) & in_limits(b[2], 2) & in_limits(b[3], 3)
    Q[:] = buf.transpose(2, 0, 1)


def ik_batch(arm: Arm, P: ArrayLike, *, verify: bool = True) -> IkBatch:
    """Vectorised closed-form IK for targets P of shape (N, 3) [m].

    Branches follow :data:`BRANCHES`; on the base axis q1 is taken as 0. Unreachable targets
    have ``valid`` all False (no exception: check ``valid.any(axis=1)``).

    Args:
        arm: The arm.
        P: Targets (N, 3) [m].
        verify: Compute FK-verified errors (costs one batched FK per branch).
    """
    Pa = check_array(P, 3, "P")
    if Pa.ndim != 2:
        raise InputError(f"P must have shape (N, 3), got {Pa.shape}")
    n = Pa.shape[0]
    Q = np.empty((n, 4, 4))
    valid = np.empty((n, 4), dtype=bool)
    within = np.empty((n, 4), dtype=bool)
    for start in range(0, n, CHUNK):
        stop = min(start + CHUNK, n)
        _ik_batch_into(arm, Pa[start:stop], Q[start:stop], valid[start:stop], within[start:stop])
    if not valid.all():
        Q[~valid] = np.nan
    if verify:
        qv = np.nan_to_num(Q)
        pos = tcp_position(arm, qv)
        perr = np.linalg.norm(pos - Pa[:, None, :], axis=-1)
        pitch = np.abs(wrap_angle(qv[..., 1] + qv[..., 2] + qv[..., 3] - arm.gamma))
        perr[~valid] = np.nan
        pitch[~valid] = np.nan
    else:
        perr = np.full((n, 4), np.nan)
        pitch = np.full((n, 4), np.nan)
    return IkBatch(Q, valid, within, perr, pitch)


# ---------------------------------------------------------------------------------------------
# numerical IK


def _task_residual(arm: Arm, q: FloatArray, p: FloatArray) -> FloatArray:
    """e = [p − p(q); −pitch(q)] (..., 4): position [m] and pitch [rad] errors."""
    pos = tcp_position(arm, q)
    pitch = wrap_angle(q[..., 1] + q[..., 2] + q[..., 3] - arm.gamma)
    return np.concatenate([p - pos, -pitch[..., None]], axis=-1)


def _task_jac(arm: Arm, q: FloatArray) -> FloatArray:
    """d(p, pitch)/dq (..., 4, 4): linear rows of J and the pitch row (0, 1, 1, 1)."""
    J = jacobian(arm, q)
    out = np.empty((*q.shape[:-1], 4, 4))
    out[..., :3, :] = J[..., :3, :]
    out[..., 3, :] = (0.0, 1.0, 1.0, 1.0)
    return out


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
    c1, s1, c2, s2, c3, s3, c4, s4 = _planar(arm, q)
    r4, h4 = arm.a4 * c4, arm.a4 * s4
    r34, h34 = arm.a3 * c3 + r4, arm.a3 * s3 + h4
    rho, hsum = arm.a2 * c2 + r34, arm.a2 * s2 + h34
    pitch = wrap_angle(q[:, 1] + q[:, 2] + q[:, 3] - arm.gamma)
    ex = p[:, 0] - c1 * rho
    ey = p[:, 1] - s1 * rho
    ez = p[:, 2] - (arm.d1 + hsum)
    ep = -pitch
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
    if method == "lm":
        if not (math.isfinite(tol) and tol > 0):
            raise InputError(f"tol must be finite and > 0, got {tol}")
        t0 = time.perf_counter()
        q_lm, it_lm = _lm_single(
            arm, tuple(pa.tolist()), qa.tolist(), tol, max_iterations, max_searches, seed
        )  # type: ignore[arg-type]
        return _solution(arm, np.array(q_lm), pa, "lm", tol, it_lm, time.perf_counter() - t0)
    if method == "paper":
        t0 = time.perf_counter()
        q_paper, it_paper = _paper(arm, pa, qa)
        dt = time.perf_counter() - t0
        return _solution(arm, q_paper, pa, "paper", PAPER_THRESHOLD_M, it_paper, dt, wrap=False)
    raise InputError(f"method must be 'lm' or 'paper', got {method!r}")


def _solution(
    arm: Arm,
    q: FloatArray,
    p: FloatArray,
    name: str,
    tol: float,
    it: int,
    dt: float,
    wrap: bool = True,
) -> IkSolution:
    """Package a numerical result, verified by (scalar) forward kinematics."""
    qs = [_wrap(v) for v in q.tolist()] if wrap else q.tolist()
    x, y, z = p.tolist()
    fx, fy, fz, pitch_raw = _fk_point(arm, *qs)
    perr = math.sqrt((fx - x) ** 2 + (fy - y) ** 2 + (fz - z) ** 2)
    pitch = abs(_wrap(pitch_raw))
    lim = arm.limits
    within = all(
        lo <= v <= hi for v, lo, hi in zip(qs, lim.position_min, lim.position_max, strict=True)
    )
    qw = np.array(qs)
    qw.flags.writeable = False
    conv = perr <= tol and pitch <= tol
    note = "" if conv else f"did not converge: residual {perr:.3g} m, pitch {pitch:.3g} rad"
    return IkSolution(qw, name, within, perr, pitch, conv, it, dt, note)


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
    a2, a3, a4, d1, g = arm.a2, arm.a3, arm.a4, arm.d1, arm.gamma
    lo, hi = arm.limits.position_min, arm.limits.position_max
    px, py, pz = p
    q = [min(max(_wrap(v), lo[j]), hi[j]) for j, v in enumerate(q0)]
    rng: np.random.Generator | None = None
    iters = in_search = 0
    searches = 1
    sin, cos, sqrt = math.sin, math.cos, math.sqrt
    while True:
        q1, q2, q3, q4 = q
        c1, s1 = cos(q1), sin(q1)
        p3 = q2 + q3 - g
        p4 = p3 + q4
        r4, h4 = a4 * cos(p4), a4 * sin(p4)
        r34, h34 = a3 * cos(p3) + r4, a3 * sin(p3) + h4
        rho, hs = r34 - a2 * sin(q2), h34 + a2 * cos(q2)
        ex, ey, ez, ep = px - c1 * rho, py - s1 * rho, pz - d1 - hs, -_wrap(p4)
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
            min(max(_wrap(q1 + d0), lo[0]), hi[0]),
            min(max(_wrap(q2 + x1), lo[1]), hi[1]),
            min(max(_wrap(q3 + x2), lo[2]), hi[2]),
            min(max(_wrap(q4 + x3), lo[3]), hi[3]),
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
) -> tuple[FloatArray, np.ndarray, np.ndarray]:
    """Vectorised LM across targets.

    Args:
        arm: The arm.
        P: Targets (N, 3) [m].
        Q0: Initial guesses (N, 4) or (4,) [rad].
        tol: Tolerance on position [m] and pitch [rad] errors.
        max_iterations: Iterations per search.
        max_searches: Searches per target (see :func:`ik_numeric`).
        seed: Seed of the restart generator.

    Returns:
        ``(q, converged, iterations)`` with shapes (N, 4), (N,), (N,); ``converged`` is
        FK-verified.
    """
    Pa = check_array(P, 3, "P")
    Qa = check_array(Q0, 4, "Q0")
    if Pa.ndim != 2:
        raise InputError(f"P must have shape (N, 3), got {Pa.shape}")
    Qa = np.broadcast_to(Qa, (Pa.shape[0], 4)).copy()
    q, it = _lm(arm, Pa, Qa, tol, max_iterations, max_searches, seed)
    q = wrap_angle(q)
    e = _task_residual(arm, q, Pa)
    conv = (np.linalg.norm(e[:, :3], axis=1) <= tol) & (np.abs(e[:, 3]) <= tol)
    return q, conv, it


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
