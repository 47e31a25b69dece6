"""Reading arms and cells from TOML, every field validated where the user wrote it.

An arm file has an ``[arm]`` table; a cell file has ``[cell]``, ``[arm]`` (with the optional
``[arm.dynamics]`` and ``[arm.payload]``), ``[menu]``, ``[stations.*]`` (home, cone, customer
and one per flavor, each a joint configuration or a TCP position) and optionally
``[geometry]``, ``[ssm]`` and ``[driver]``. Lengths are in metres and angles in degrees, the
suffixes say so (``a2_m``, ``gamma_deg``). Every error names the file, the field, the value as
written and what is allowed.

Every table and field, with a whole cell file: ``docs/internals.md``, "Cell and arm files".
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
    try:
        exists = Path(key).exists()
    except OSError:  # a name the system cannot look up (too long, …): read_toml says why
        exists = True
    if key in SHIPPED and not exists:
        text = resources.files("conebot.data").joinpath(f"{key}.toml").read_text("utf-8")
        return cell_from_mapping(tomllib.loads(text), source=key + SHIPPED_SUFFIX)
    if key and not exists:  # a mistyped name as much as a missing file: name both choices
        raise ConfigError(f"{key}: file not found, and not a shipped cell ({', '.join(SHIPPED)})")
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
