"""Generic standard-DH serial chains: data and batched kinematics for any such chain.

Convention (Spong): ``A_i = Rz(theta_i) · Tz(d_i) · Tx(a_i) · Rx(alpha_i)``. For a
revolute row the joint variable adds to ``theta``; for a prismatic row it adds to ``d``.
The conebot arm is one instance (:func:`conebot.model.arm.dh_chain`); so are the paper's mistaken
tables (:mod:`conebot.paper`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from conebot._validate import FloatArray, check_array
from conebot.errors import ConfigError

JointKind = Literal["revolute", "prismatic"]


@dataclass(frozen=True, slots=True)
class DHRow:
    """One standard-DH row.

    Attributes:
        a: Link length along x_i [m].
        alpha: Link twist about x_i [rad].
        d: Offset along z_{i-1} [m] (added to q for prismatic rows).
        theta: Joint angle offset about z_{i-1} [rad] (added to q for revolute rows).
        kind: ``"revolute"`` or ``"prismatic"``.
    """

    a: float
    alpha: float
    d: float
    theta: float
    kind: JointKind = "revolute"

    def __post_init__(self) -> None:
        if self.kind not in ("revolute", "prismatic"):
            raise ConfigError(f"DHRow.kind must be 'revolute' or 'prismatic', got {self.kind!r}")
        for name in ("a", "alpha", "d", "theta"):
            value = getattr(self, name)
            if not np.isfinite(value):
                raise ConfigError(f"DHRow.{name} must be finite, got {value}")


@dataclass(frozen=True, slots=True)
class DHChain:
    """A serial chain of standard-DH rows, base frame 0 to tool frame n."""

    rows: tuple[DHRow, ...]

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.rows)


def _dh_transforms(chain: DHChain, q: FloatArray) -> FloatArray:
    """Link transforms A_i of shape (..., n, 4, 4) for joint values q of shape (..., n)."""
    a = np.array([r.a for r in chain.rows])
    alpha = np.array([r.alpha for r in chain.rows])
    prismatic = np.array([r.kind == "prismatic" for r in chain.rows])
    theta = np.array([r.theta for r in chain.rows]) + np.where(prismatic, 0.0, q)
    d = np.array([r.d for r in chain.rows]) + np.where(prismatic, q, 0.0)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    A = np.zeros((*q.shape, 4, 4))
    A[..., 0, 0] = ct
    A[..., 0, 1] = -st * ca
    A[..., 0, 2] = st * sa
    A[..., 0, 3] = a * ct
    A[..., 1, 0] = st
    A[..., 1, 1] = ct * ca
    A[..., 1, 2] = -ct * sa
    A[..., 1, 3] = a * st
    A[..., 2, 1] = sa
    A[..., 2, 2] = ca
    A[..., 2, 3] = d
    A[..., 3, 3] = 1.0
    return A


def chain_frames(chain: DHChain, q: ArrayLike) -> FloatArray:
    """Frames 0..n of a DH chain in the base frame.

    Args:
        chain: The DH chain.
        q: Joint values of shape (..., n) [rad or m].

    Returns:
        Poses of shape (..., n + 1, 4, 4); index 0 is the identity (base frame).

    Example:
        >>> chain = DHChain((DHRow(a=1.0, alpha=0.0, d=0.0, theta=0.0),))
        >>> chain_frames(chain, [0.5]).shape
        (2, 4, 4)
    """
    qa = check_array(q, chain.n, "q")
    A = _dh_transforms(chain, qa)
    out = np.empty((*qa.shape[:-1], chain.n + 1, 4, 4))
    out[..., 0, :, :] = np.eye(4)
    for i in range(chain.n):
        out[..., i + 1, :, :] = out[..., i, :, :] @ A[..., i, :, :]
    return out


def chain_fk(chain: DHChain, q: ArrayLike) -> FloatArray:
    """Tool pose T_base_tool of shape (..., 4, 4) for joint values q of shape (..., n)."""
    return chain_frames(chain, q)[..., -1, :, :]


def chain_jacobian(chain: DHChain, q: ArrayLike) -> FloatArray:
    """Geometric Jacobian of the tool origin, shape (..., 6, n), rows [linear; angular].

    Column i is ``[z_{i-1} × (o_n − o_{i-1}); z_{i-1}]`` for a revolute joint and
    ``[z_{i-1}; 0]`` for a prismatic one, all in the base frame.
    """
    F = chain_frames(chain, q)
    z = F[..., :-1, :3, 2]  # (..., n, 3)
    o = F[..., :-1, :3, 3]
    on = F[..., -1:, :3, 3]
    prismatic = np.array([r.kind == "prismatic" for r in chain.rows])[:, None]
    lin = np.where(prismatic, z, np.cross(z, on - o))
    ang = np.where(prismatic, 0.0, z)
    return np.concatenate([lin, ang], axis=-1).swapaxes(-1, -2)
