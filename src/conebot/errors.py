"""One error root for conebot; every failure the library reports is a subclass.

Messages name the bad value, what would have been allowed, and where the value came
from (file and field, flag, or argument), so a user can fix the input without reading code.
"""

from __future__ import annotations


class ConebotError(Exception):
    """Root of every error conebot raises on purpose."""


class InputError(ConebotError, ValueError):
    """A value passed to the public API is malformed: wrong shape, NaN/inf, wrong type."""


class ConfigError(ConebotError, ValueError):
    """A configuration (arm or cell file, or its in-memory equivalent) is invalid."""


class UnreachableError(ConebotError):
    """A requested TCP position lies outside the level-cone workspace."""


class JointLimitError(ConebotError):
    """A configuration or motion would leave the joint limits."""


class OrderError(ConebotError):
    """A customer order is malformed: unknown flavor, too few or too many flavors."""


class InfeasibleError(ConebotError):
    """A request is well-formed but cannot be met (time limit, singularity, limits)."""
