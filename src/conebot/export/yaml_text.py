"""YAML text for ROS 2 parameter and message files, written without a YAML library.

Block style, two spaces per level; floats always with a ``.`` or an exponent (YAML 1.1 readers
such as PyYAML and ROS 2's yaml-cpp then read them as floats, never as integers); strings
quoted only where a reader could take them for something else.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping
from typing import Any

from conebot.errors import InputError

_PLAIN = re.compile(r"^[A-Za-z_][A-Za-z0-9_./\-]*$")
_RESERVED = {"y", "n", "yes", "no", "on", "off", "true", "false", "null", "~"}
"""Words YAML 1.1 reads as booleans or null when unquoted."""


def yaml_float(x: float) -> str:
    """A float YAML 1.1 readers (PyYAML) parse as a float: a '.' in the mantissa always.

    Example:
        >>> yaml_float(2.0), yaml_float(1e-20)
        ('2.0', '1.0e-20')
    """
    s = repr(float(x))
    mant, _, exp = s.partition("e")
    if "." not in mant:
        mant += ".0"
    return mant + (f"e{'+' if not exp.startswith('-') else ''}{exp.lstrip('+')}" if exp else "")


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if v != v or v in (float("inf"), float("-inf")):
            raise InputError.invalid("value", v, "a finite number", "YAML file")
        return yaml_float(v)
    if isinstance(v, str):
        return v if _PLAIN.match(v) and v.lower() not in _RESERVED else json.dumps(v)
    raise InputError.invalid("value", v, "a bool, number, string, list or mapping", "YAML file")


def _lines(data: Any, indent: int) -> list[str]:
    pad = "  " * indent
    out: list[str] = []
    if isinstance(data, Mapping):
        for key, v in data.items():
            k = _scalar(str(key))
            if isinstance(v, Mapping | list | tuple):
                if len(v):
                    out += [f"{pad}{k}:", *_lines(v, indent + 1)]
                else:
                    out.append(f"{pad}{k}: {'{}' if isinstance(v, Mapping) else '[]'}")
            else:
                out.append(f"{pad}{k}: {_scalar(v)}")
        return out
    for v in data:
        if isinstance(v, Mapping | list | tuple) and not len(v):
            out.append(f"{pad}- {'{}' if isinstance(v, Mapping) else '[]'}")
        elif isinstance(v, Mapping | list | tuple):
            inner = _lines(v, indent + 1)
            out.append(f"{pad}- {inner[0].lstrip()}")
            out += inner[1:]
        else:
            out.append(f"{pad}- {_scalar(v)}")
    return out


def dump(data: Mapping[str, Any], comment: str = "") -> str:
    """A mapping as YAML text, with ``comment`` (lines) as ``#`` lines on top.

    Args:
        data: Nested mappings and lists of bools, ints, finite floats and strings.
        comment: Text put first, each line as a ``#`` comment (none when empty).

    Returns:
        The YAML document, ending in a newline.

    Raises:
        InputError: A value that is not finite or of another type.

    Example:
        >>> print(dump({"arm": {"joints": ["joint1"], "rate": 100, "on": True}}), end="")
        arm:
          joints:
            - joint1
          rate: 100
          "on": true
    """
    head = [f"# {line}".rstrip() for line in comment.splitlines()]
    return "\n".join([*head, *_lines(data, 0)]) + "\n"
