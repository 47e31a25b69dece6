"""conebot: kinematics, IK, planning and safety for a multi-flavor soft-serve robot arm.

The curated public API (SI units: m, s, rad)::

    import conebot
    arm = conebot.seed_arm()
    T = conebot.fk(arm, [0, 0, 0, 0])                   # (4, 4) tool pose
    sols = conebot.ik(arm, [0.5, 0.2, 1.3])             # every level-cone branch
    cell = conebot.load_cell("default")                 # the paper's cell
    plan = conebot.plan_order(["vanilla", "mango"], cell)   # verified: plan.verification
    contacts = conebot.check_collisions(plan, cell)
    tau = conebot.inverse_dynamics(cell.arm, q, qd, qdd, payload)   # (..., 4) [N·m]

The paper's own (mistaken) models: :mod:`conebot.paper` only. Layers: ``tests/test_layers.py``.
"""

from conebot._version import __version__ as __version__
from conebot.config import default_cell, load_arm, load_cell
from conebot.dynamics import gravity_torque, inverse_dynamics
from conebot.errors import (
    ConebotError,
    ConfigError,
    InfeasibleError,
    InputError,
    OrderError,
    UnreachableError,
)
from conebot.ik import (
    BRANCHES,
    IkBatch,
    IkNumericBatch,
    IkSolution,
    ik,
    ik_batch,
    ik_numeric,
    ik_numeric_batch,
    workspace_excess,
)
from conebot.model.arm import Arm, JointLimits, dh_chain, seed_arm
from conebot.model.dh import DHChain, DHRow, chain_fk, chain_frames, chain_jacobian
from conebot.model.kinematics import (
    fk,
    frames,
    jacobian,
    level_configuration,
    level_q4,
    link4_pitch,
    task_jacobian,
    tcp_position,
    tcp_velocity_acceleration,
    wrap_angle,
)
from conebot.model.shapes import MovingSphere
from conebot.model.singularity import (
    SingularityReport,
    singular_distances,
    singularity_margin,
    singularity_report,
    task_det_closed_form,
)
from conebot.planning import (
    Cell,
    ContactReport,
    Plan,
    Segment,
    VerificationReport,
    all_orders,
    check_collisions,
    parse_order,
    plan_order,
    verify_plan,
)
from conebot.safety import SafePlan, constant_velocity, load_track_csv, monitor_plan

__all__ = [
    "BRANCHES",
    "Arm",
    "Cell",
    "ConebotError",
    "ConfigError",
    "ContactReport",
    "DHChain",
    "DHRow",
    "IkBatch",
    "IkNumericBatch",
    "IkSolution",
    "InfeasibleError",
    "InputError",
    "JointLimits",
    "MovingSphere",
    "OrderError",
    "Plan",
    "SafePlan",
    "Segment",
    "SingularityReport",
    "UnreachableError",
    "VerificationReport",
    "all_orders",
    "chain_fk",
    "chain_frames",
    "chain_jacobian",
    "check_collisions",
    "constant_velocity",
    "default_cell",
    "dh_chain",
    "fk",
    "frames",
    "gravity_torque",
    "ik",
    "ik_batch",
    "ik_numeric",
    "ik_numeric_batch",
    "inverse_dynamics",
    "jacobian",
    "level_configuration",
    "level_q4",
    "link4_pitch",
    "load_arm",
    "load_cell",
    "load_track_csv",
    "monitor_plan",
    "parse_order",
    "plan_order",
    "seed_arm",
    "singular_distances",
    "singularity_margin",
    "singularity_report",
    "task_det_closed_form",
    "task_jacobian",
    "tcp_position",
    "tcp_velocity_acceleration",
    "verify_plan",
    "workspace_excess",
    "wrap_angle",
]
