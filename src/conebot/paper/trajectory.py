"""The paper's trajectory planning, reproduced: unsynchronized joints (error 3), the typo (4).

``trajplan`` gives each joint its own bang-bang switching time, then ``full_traj`` stacks the
joints sample by sample on one time axis; conebot's synchronized straight move
(:mod:`conebot.trajectory.move`) is what the paper meant.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.paper.kinematics import PAPER_GAMMA


def paper_trajplan(
    q0: float, qf: float, t0: float, alpha: float, interval: int
) -> tuple[FloatArray, FloatArray]:
    """The paper's ``trajplan``: one joint's bang-bang law sampled at ``2·interval`` points.

    Each joint gets its own switching time ts = √(|qf − q0| / α); the sample times are
    ``t0 + [linspace(0, ts, interval), linspace(ts, 2ts, interval)]``.
    """
    if qf == q0:
        return np.full(2 * interval, t0), np.full(2 * interval, q0)
    sign = 1.0 if qf > q0 else -1.0
    ts = math.sqrt(abs(qf - q0) / alpha)
    t1 = np.linspace(0.0, ts, interval)
    t2 = np.linspace(ts, 2 * ts, interval)
    pos1 = 0.5 * alpha * t1**2
    pos2 = -0.5 * alpha * t2**2 + 2 * alpha * ts * t2 - alpha * ts**2
    return t0 + np.concatenate([t1, t2]), q0 + sign * np.concatenate([pos1, pos2])


def paper_move(
    q_from: ArrayLike, q_to: ArrayLike, alpha: float, interval: int, gamma: float = PAPER_GAMMA
) -> tuple[FloatArray, FloatArray]:
    """The paper's ``full_traj`` for one move: joints planned separately, stacked by index.

    Returns the time vector the paper keeps (that of the *last* joint planned, joint 3) and
    the (4, 2·interval) joint samples, joint 4 from its level formula π/2 − γ − q2 − q3.
    Every joint's samples are thereby shown at joint 3's times (error 3).
    """
    a = check_array(q_from, 3, "q_from")
    b = check_array(q_to, 3, "q_to")
    traj = np.empty((4, 2 * interval))
    t = np.zeros(2 * interval)
    for i in range(3):
        t, traj[i] = paper_trajplan(float(a[i]), float(b[i]), 0.0, alpha, interval)
    traj[3] = math.pi / 2 - gamma - traj[1] - traj[2]
    return t, traj


def paper_joint4_peak_accel(q_from: ArrayLike, q_to: ArrayLike, alpha: float) -> float:
    """Peak |q̈4| [rad/s²] when each joint runs its own bang-bang law in real time.

    With q4 = const − q2 − q3 and both q2 and q3 accelerating at ±α at once, joint 4 sees up
    to 2α: the acceleration bound the paper imposes on every joint is broken (error 3).
    """
    a = check_array(q_from, 3, "q_from")
    b = check_array(q_to, 3, "q_to")
    ts = [math.sqrt(abs(float(b[i] - a[i])) / alpha) for i in (1, 2)]
    sg = [math.copysign(1.0, float(b[i] - a[i])) if b[i] != a[i] else 0.0 for i in (1, 2)]
    t = np.union1d(np.linspace(0, 2 * max(ts), 20001), [ts[0], ts[1], 2 * ts[0], 2 * ts[1]])

    def acc(k: int) -> FloatArray:
        return sg[k] * alpha * np.where(t < ts[k], 1.0, np.where(t < 2 * ts[k], -1.0, 0.0))

    return float(np.max(np.abs(acc(0) + acc(1))))


def paper_deceleration_text(t: ArrayLike, alpha: float, ts: float) -> FloatArray:
    """The deceleration law as printed in the paper's text: −αt²/2 + 2αt_s·t² − αt_s² (typo)."""
    ta = np.asarray(t, dtype=np.float64)
    return -alpha * ta**2 / 2 + 2 * alpha * ts * ta**2 - alpha * ts**2


def paper_deceleration_listing(t: ArrayLike, alpha: float, ts: float) -> FloatArray:
    """The deceleration law of the paper's MATLAB listing (correct): −αt²/2 + 2αt_s·t − αt_s²."""
    ta = np.asarray(t, dtype=np.float64)
    return -alpha * ta**2 / 2 + 2 * alpha * ts * ta - alpha * ts**2
