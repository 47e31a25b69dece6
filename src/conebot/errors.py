"""One error root for conebot; every failure the library reports on purpose is a subclass.

Messages name the bad value, what would have been allowed, and where the value came from
(file and field, or argument), so a user can fix the input without reading code. The
library never names a command-line flag: the command line adds the flag itself.

Errors about one value carry it as typed fields (``where``, ``name``, ``value``, ``allowed``)
and build their message from them; :meth:`InputError.invalid` and :meth:`ConfigError.invalid`
make such errors. Structural problems (a missing table, a wrong shape) keep a free message.
"""

from __future__ import annotations

from typing import Any, TypeVar

_E = TypeVar("_E", bound="InvalidValueError")


class ConebotError(Exception):
    """Root of every error conebot raises on purpose."""


class InvalidValueError(ConebotError):
    """An error about one value; :meth:`invalid` builds it from typed fields.

    Attributes:
        where: Where the value came from ("cell.toml: stations.cone", "argument q"), or "".
        name: The value's name as the user wrote it (a field or parameter name), or "".
        value: The value as the user wrote it, or None.
        allowed: What would have been allowed, or "".
    """

    where: str = ""
    name: str = ""
    value: Any = None
    allowed: str = ""

    @classmethod
    def invalid(
        cls: type[_E], name: str, value: Any, allowed: str, where: str = "", *, why: str = ""
    ) -> _E:
        """``{where}.{name} = {value!r} is {why or 'invalid'}; allowed: {allowed}``.

        Example:
            >>> str(ConfigError.invalid("dwell_s", -1.0, "finite and ≥ 0 [s]", "c.toml: cone"))
            'c.toml: cone.dwell_s = -1.0 is invalid; allowed: finite and ≥ 0 [s]'
        """
        head = f"{where}.{name}" if where and name else (where or name)
        err = cls(f"{head} = {value!r} is {why or 'invalid'}; allowed: {allowed}")
        err.where, err.name, err.value, err.allowed = where, name, value, allowed
        return err


class InputError(InvalidValueError, ValueError):
    """A value passed to the public API is malformed: wrong shape, NaN/inf, out of range."""


class OutputError(InputError):
    """A path given to write to cannot take the output (or a file to read is not what it
    should be); nothing was changed there.

    Attributes:
        path: The path as the caller gave it.
        reason: Why ("no space left on device", "is a directory", "no reader on FIFO", …).
        target: Where ``path`` leads through symbolic links, when that is somewhere else.

    Example:
        >>> str(OutputError("out.csv", "is a directory"))
        'out.csv: is a directory'
        >>> str(OutputError("link.csv", "cannot write (Permission denied)", "/etc/x.csv"))
        'link.csv (a link to /etc/x.csv): cannot write (Permission denied)'
    """

    def __init__(self, path: object, reason: str, target: object = None) -> None:
        self.path, self.reason = str(path), reason
        self.target = None if target is None or str(target) == str(path) else str(target)
        head = self.path if self.target is None else f"{self.path} (a link to {self.target})"
        super().__init__(f"{head}: {reason}")
        self.where, self.value, self.allowed = self.path, self.path, ""


class ConfigError(InvalidValueError, ValueError):
    """A configuration (arm or cell file, or its in-memory equivalent) is invalid."""


class OrderError(InvalidValueError, ValueError):
    """A customer order is malformed: unknown flavor, too few or too many flavors."""


class UnreachableError(ConebotError):
    """A requested TCP position lies outside the level-cone workspace.

    Attributes:
        target: The target (x, y, z) [m].
        excess_m: Its distance outside the workspace [m].
        arm_name: The arm's name.
        wrist_range_m: (inner, outer) radius of the wrist's annulus about joint 2 [m].
    """

    def __init__(
        self,
        target: tuple[float, float, float],
        excess_m: float,
        arm_name: str,
        wrist_range_m: tuple[float, float],
    ) -> None:
        self.target, self.excess_m = target, excess_m
        self.arm_name, self.wrist_range_m = arm_name, wrist_range_m
        x, y, z = target
        lo, hi = wrist_range_m
        super().__init__(
            f"target p = ({x:.6g}, {y:.6g}, {z:.6g}) m is outside the level-cone workspace of "
            f"arm '{arm_name}' by {excess_m:.6g} m (wrist must lie between {lo:.6g} and "
            f"{hi:.6g} m from joint 2)"
        )


class InfeasibleError(ConebotError):
    """A request is well-formed but cannot be met (time limit, singularity, limits).

    Attributes:
        report: The verifier's report when a plan failed verification, else None.
    """

    def __init__(self, message: str, report: Any = None) -> None:
        super().__init__(message)
        self.report = report


class LockedError(ConebotError):
    """Another process holds the lock.

    Attributes:
        what: What is locked, in words ("database /srv/shop.sqlite").
        holder: Who holds it ("process 1234 (conebot shop ...)"), or "" when unknown.
    """

    def __init__(self, what: str, holder: str) -> None:
        self.what, self.holder = what, holder
        super().__init__(
            f"{what} is held by {holder or 'another process'}; one controller "
            "per arm: stop that one first"
        )
