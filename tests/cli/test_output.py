"""Output: strict JSON, safe printing on any terminal."""

from __future__ import annotations

import io
import json

import numpy as np

from conebot.cli.output import dumps, jsonable, say


def test_json_is_strict() -> None:
    payload = {
        "a": np.array([1.0, np.inf, -np.inf, np.nan]),
        "b": np.float64(2),
        "c": np.int64(3),
        "d": (np.bool_(True),),
        "e": {"f": float("nan")},
    }
    text = dumps(payload)
    data = json.loads(text, parse_constant=lambda t: (_ for _ in ()).throw(ValueError(t)))
    assert data == {"a": [1.0, None, None, None], "b": 2.0, "c": 3, "d": [True], "e": {"f": None}}
    assert jsonable([np.float32(0.5)]) == [0.5]


def test_say_replaces_what_the_terminal_cannot_show() -> None:
    raw = io.BytesIO()
    out = io.TextIOWrapper(raw, encoding="ascii")
    say("q̇ → 1 m/s²", out)
    out.flush()
    assert raw.getvalue().decode("ascii") == "q? ? 1 m/s?\n"
