"""conebot: kinematics, IK, singularity analysis and order planning for a soft-serve robot.

Public API (SI units: m, s, rad)::

    import conebot
    arm = conebot.seed_arm()
    T = conebot.fk(arm, [0, 0, 0, 0])          # (4, 4) tool pose
    J = conebot.jacobian(arm, [0, 0, 0, 0])    # (6, 4) geometric Jacobian
    rep = conebot.singularity_report(arm, [0, 0, 0, 0])
"""

from conebot.arm import Arm, JointLimits, dh_chain, load_arm, seed_arm
from conebot.dh import DHChain, DHRow, chain_fk, chain_frames, chain_jacobian
from conebot.errors import (
    ConebotError,
    ConfigError,
    InfeasibleError,
    InputError,
    JointLimitError,
    OrderError,
    UnreachableError,
)
from conebot.ik import (
    BRANCHES,
    IkBatch,
    IkSolution,
    ik,
    ik_batch,
    ik_numeric,
    ik_numeric_batch,
    workspace_excess,
)
from conebot.kinematics import (
    fk,
    frames,
    jacobian,
    level_configuration,
    level_q4,
    link4_pitch,
    task_jacobian,
    tcp_position,
    wrap_angle,
)
from conebot.paper import paper_results_chain
from conebot.singularity import (
    SingularityReport,
    singular_distances,
    singularity_margin,
    singularity_report,
    task_det_closed_form,
)

__version__ = "0.1.0"

__all__ = [
    "BRANCHES",
    "Arm",
    "ConebotError",
    "ConfigError",
    "DHChain",
    "DHRow",
    "IkBatch",
    "IkSolution",
    "InfeasibleError",
    "InputError",
    "JointLimitError",
    "JointLimits",
    "OrderError",
    "SingularityReport",
    "UnreachableError",
    "chain_fk",
    "chain_frames",
    "chain_jacobian",
    "dh_chain",
    "fk",
    "frames",
    "ik",
    "ik_batch",
    "ik_numeric",
    "ik_numeric_batch",
    "jacobian",
    "level_configuration",
    "level_q4",
    "link4_pitch",
    "load_arm",
    "paper_results_chain",
    "seed_arm",
    "singular_distances",
    "singularity_margin",
    "singularity_report",
    "task_det_closed_form",
    "task_jacobian",
    "tcp_position",
    "workspace_excess",
    "wrap_angle",
]
