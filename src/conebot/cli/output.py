"""Printing: text for people, strict JSON for programs, files written atomically."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from conebot._files import atomic_path


def jsonable(x: Any) -> Any:
    """Plain JSON values: numpy to lists and floats, non-finite floats to None.

    Example:
        >>> jsonable({"a": np.array([1.0, np.inf]), "b": (np.float64("nan"),)})
        {'a': [1.0, None], 'b': [None]}
    """
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


def dumps(payload: Any) -> str:
    """Strict JSON (``allow_nan=False``: no NaN or Infinity tokens), indented."""
    return json.dumps(jsonable(payload), indent=2, allow_nan=False, ensure_ascii=False)


def say(text: str, stream: Any = None) -> None:
    """Print a line, replacing what the terminal's encoding cannot show."""
    out = stream if stream is not None else sys.stdout
    enc = getattr(out, "encoding", None) or "utf-8"
    out.write(text.encode(enc, errors="replace").decode(enc) + "\n")


def emit(args: argparse.Namespace, payload: dict[str, Any], text: str) -> None:
    """``--json``: the payload as strict JSON; otherwise the text."""
    say(dumps(payload) if getattr(args, "json", False) else text)


def fmt_matrix(m: np.ndarray, width: int = 10, prec: int = 6) -> str:
    """A matrix as aligned rows of fixed-point numbers."""
    return "\n".join("  [" + " ".join(f"{v:{width}.{prec}f}" for v in row) + " ]" for row in m)


def write_csv(path: str, header: list[str], data: np.ndarray) -> None:
    """Write rows of numbers as CSV with a header, atomically."""
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
