"""The YAML writer: what PyYAML reads back is what was written, words YAML 1.1 would turn into
booleans or numbers stay strings, floats stay floats, and non-finite numbers are refused."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from conebot import InputError
from conebot.export.yaml_text import dump

WORDS = [
    "joint1",
    "position",
    "yes",
    "No",
    "on",
    "OFF",
    "null",
    "~",
    "1.5",
    "0x10",
    "a b",
    "kdl_kinematics_plugin/KDLKinematicsPlugin",
    "",
    "-x",
    "é",
    "#c",
    "a: b",
]


def _random(rng: np.random.Generator, depth: int) -> Any:
    kind = rng.integers(0, 6 if depth < 3 else 4)
    if kind == 0:
        return bool(rng.integers(0, 2))
    if kind == 1:
        return int(rng.integers(-1000, 1000))
    if kind == 2:
        return float(rng.choice([0.0, 1.0, -2.5, 1e-20, 3.0e30, math.pi, 100.0]))
    if kind == 3:
        return str(rng.choice(WORDS))
    if kind == 4:
        return [_random(rng, depth + 1) for _ in range(rng.integers(0, 4))]
    return {
        str(rng.choice(WORDS)) + str(k): _random(rng, depth + 1) for k in range(rng.integers(0, 4))
    }


def test_pyyaml_reads_back_what_was_written() -> None:
    yaml = pytest.importorskip("yaml")
    rng = np.random.default_rng(11)
    for _ in range(500):
        data = {f"k{i}": _random(rng, 0) for i in range(int(rng.integers(1, 5)))}
        back = yaml.safe_load(dump(data, "a comment\nof two lines"))
        assert back == data
        assert _types(back) == _types(data)  # 2.0 stays a float, "1.5" a string


def _types(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _types(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_types(v) for v in x]
    return type(x).__name__


def test_non_finite_numbers_and_other_types_are_refused() -> None:
    with pytest.raises(InputError, match="value = inf is invalid"):
        dump({"a": math.inf})
    with pytest.raises(InputError, match="value = nan is invalid"):
        dump({"a": [math.nan]})
    with pytest.raises(InputError, match="a bool, number, string, list or mapping"):
        dump({"a": object()})
