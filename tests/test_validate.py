"""The edge parsers: one of each, every refusal naming the value as written."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot._validate import (
    check_array,
    parse_float,
    reject_unknown,
    toml_number,
    toml_table,
    toml_vector,
)
from conebot.errors import ConfigError, InputError


def test_check_array() -> None:
    assert check_array([[1, 2, 3]], 3, "p").shape == (1, 3)
    for bad, match in (
        ("x", "numeric"),
        ([1, 2], r"shape \(\.\.\., 3\)"),
        ([1, math.nan, 3], "finite"),
        ([[1, 2, math.inf]], "finite"),
    ):
        with pytest.raises(InputError, match=match):
            check_array(bad, 3, "p")


@pytest.mark.parametrize(("text", "value"), [("1", 1.0), ("-1e-3", -1e-3), (" 2.5 ", 2.5)])
def test_parse_float_reads_numbers(text: str, value: float) -> None:
    assert parse_float(text, "x") == value


@pytest.mark.parametrize(
    ("text", "why"),
    [("abc", "not a number"), ("nan", "not finite"), ("-inf", "not finite"), ("", "not a number")],
)
def test_parse_float_refuses_with_the_text(text: str, why: str) -> None:
    with pytest.raises(InputError, match=f"x = {text!r} is {why}"):
        parse_float(text, "x")


def test_toml_fields() -> None:
    t = {"a": 1, "b": True, "c": float("nan"), "v": [1, 2.5, 3], "w": 4.0, "s": {"k": 1}, "n": 5}
    assert toml_number(t, "a", "f.toml: x", "> 0") == 1.0
    assert toml_number(t, "zz", "f.toml: x", "> 0", 7.0) == 7.0
    with pytest.raises(ConfigError, match=r"f\.toml: x\.b = True is not a number"):
        toml_number(t, "b", "f.toml: x", "> 0")
    with pytest.raises(ConfigError, match=r"x\.c = nan is not a number \(NaN\)"):
        toml_number(t, "c", "f.toml: x", "> 0")
    with pytest.raises(ConfigError, match="missing required field zz"):
        toml_number(t, "zz", "f.toml: x", "> 0")
    assert toml_number(t, "a", "x", "> 0", ok=lambda v: v > 0) == 1.0
    assert toml_number(t, "zz", "x", "> 0", -1.0, ok=lambda v: v > 0) == -1.0  # the default
    with pytest.raises(ConfigError, match=r"x\.n = 5 is invalid; allowed: < 5"):
        toml_number(t, "n", "x", "< 5", ok=lambda v: v < 5)
    np.testing.assert_array_equal(toml_vector(t, "v", 3, "x", "3 numbers"), [1, 2.5, 3])
    np.testing.assert_array_equal(toml_vector(t, "w", 4, "x", "4", broadcast=True), [4.0] * 4)
    with pytest.raises(ConfigError, match=r"x\.w = 4\.0 is invalid"):
        toml_vector(t, "w", 4, "x", "4 numbers")
    assert toml_table(t, "s", "f.toml") == {"k": 1}
    assert toml_table(t, "missing", "f.toml", required=False) == {}
    with pytest.raises(ConfigError, match=r"f\.toml: n must be a table \(\[n\]\), got 5"):
        toml_table(t, "n", "f.toml")
    with pytest.raises(ConfigError, match=r"unknown field\(s\) b, c.*allowed: a"):
        reject_unknown({"a": 1, "b": 2, "c": 3}, ("a",), "x")
