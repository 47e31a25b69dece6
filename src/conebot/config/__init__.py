"""Reading arms and cells from TOML, every field validated where the user wrote it.

An arm file has an ``[arm]`` table; a cell file has ``[cell]``, ``[arm]``, ``[menu]``,
``[stations.*]`` and optionally ``[geometry]`` and ``[ssm]``::

    [cell]
    name = "default"
    max_cycle_s = 60.0              # a whole order cycle must fit in this
    singularity_margin_m = 0.05     # required along every move (metres)
    cone_accel_max_mps2 = 2.5       # optional: TCP acceleration bound so the swirl stays on

    [arm]
    d1_m = 1.0                      # lengths in metres, angles in degrees (suffixes say so)
    a2_m = 1.0
    a3_m = 1.0
    a4_m = 1.0
    gamma_deg = 45.0
    acceleration_max_deg_s2 = 10.0  # one value, or one per joint
    velocity_max_deg_s = inf        # optional, default inf
    jerk_max_deg_s3 = inf           # optional, default inf
    position_min_deg = -180.0       # optional, default -180
    position_max_deg = 180.0        # optional, default 180

    [arm.dynamics]                  # optional: masses and motors (see conebot.config.inertia_file)
    torque_max_nm = [12, 12, 6, 2]  # required there; link masses default from the capsules

    [arm.payload]                   # optional: the cone and its portions
    cone_mass_kg = 0.02
    portion_mass_kg = 0.085

    [menu]
    flavors = ["vanilla", "chocolate", "mango"]   # each needs a station of the same name

    [stations.home]                 # required: home, cone, customer, and one per flavor
    q_deg = [0, 0, 0]               # joints q1..q3 (q_rad also accepted); q4 keeps the cone level
    dwell_s = 0.0

    [stations.vanilla]
    position_m = [0.32, 0.18, 0.30] # or a TCP position, solved by closed-form IK
    branch = "front-elbow-up"       # optional preferred IK branch
    dwell_s = 4.0

Every error names the file, the field, the value as written and what is allowed.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from conebot.config.arm_file import arm_from_mapping, load_arm
from conebot.config.cell_file import cell_from_mapping, geometry_from_mapping, ssm_from_mapping
from conebot.config.toml import read_toml
from conebot.errors import ConfigError
from conebot.model.cell import Cell

__all__ = [
    "SHIPPED",
    "arm_from_mapping",
    "cell_from_mapping",
    "cell_text",
    "default_cell",
    "geometry_from_mapping",
    "load_arm",
    "load_cell",
    "read_toml",
    "ssm_from_mapping",
]

SHIPPED = ("default", "compact", "counter")
"""Cells shipped with conebot, loadable by name."""
SHIPPED_SUFFIX = " (shipped)"
"""How :func:`load_cell` marks a shipped cell's ``source``."""


def load_cell(path_or_name: str | Path) -> Cell:
    """Load a cell from a TOML file, or a shipped cell by name (``"default"``, ``"compact"``).

    Raises:
        ConfigError: Naming the file, the field, the bad value and the allowed range.

    Example:
        >>> load_cell("compact").menu
        ('vanilla', 'chocolate', 'mango')
    """
    key = str(path_or_name)
    exists = Path(key).exists()
    if key in SHIPPED and not exists:
        text = resources.files("conebot.data").joinpath(f"{key}.toml").read_text("utf-8")
        return cell_from_mapping(tomllib.loads(text), source=key + SHIPPED_SUFFIX)
    if key and not exists:  # a mistyped name as much as a missing file: name both choices
        raise ConfigError(f"{key}: file not found, and not a shipped cell "
                          f"({', '.join(SHIPPED)})")  # fmt: skip
    return cell_from_mapping(read_toml(path_or_name), source=key)


def cell_text(cell: Cell) -> str | None:
    """The TOML text a cell was loaded from (a shipped cell's, or its file's if it is still
    there), or None (a cell built in code, a file since removed).

    Example:
        >>> cell_text(load_cell("compact")).startswith("#")
        True
    """
    src = cell.source
    if src.endswith(SHIPPED_SUFFIX) and src[: -len(SHIPPED_SUFFIX)] in SHIPPED:
        name = src[: -len(SHIPPED_SUFFIX)]
        return resources.files("conebot.data").joinpath(f"{name}.toml").read_text("utf-8")
    try:
        return Path(src).read_text("utf-8")
    except (OSError, UnicodeDecodeError):
        return None


def default_cell() -> Cell:
    """The paper's Figure 9 cell (see ``data/default.toml``)."""
    return load_cell("default")
