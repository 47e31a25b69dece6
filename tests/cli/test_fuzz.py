"""Property-based fuzzing of the whole command line, in-process.

Every command is run with argument lists drawn from a vocabulary of valid and hostile values
(absurd numbers, wrong counts, values that look like flags, empty strings, bad paths, broken
TOML/CSV/order files, flags that mean nothing for the command). The promise under test:

* the exit code is 0, 1 or 2 (argparse's SystemExit included);
* nothing but SystemExit escapes ``main`` (no traceback), and nothing hangs;
* on exit 1 or 2, stderr is exactly one non-empty line (``serve``: one line per rejected
  order line, each starting with ``conebot serve:``); warnings count as stderr lines, as they
  would in a terminal;
* ``--json`` output is strict JSON (no NaN/Infinity tokens).

Set ``CONEBOT_FUZZ_COLLECT=failures.jsonl`` to survey instead: every failing example is
appended to that file and the tests pass.

The examples are drawn deterministically (``derandomize=True``); shrinking is off because an
example that hangs would be re-run for every shrink step (the vocabulary is small enough that
the first falsifying example is already readable).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import sys
import warnings
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, Phase, currently_in_test_context, event, given, settings
from hypothesis import strategies as st

from conebot.cli import main

HANG_S = 30
"""An example using more CPU seconds than this is a hang (the CLI promises none). The first
example of a command compiles its kernels into an empty numba cache (a fresh clone, CI's
generic-CPU pass): ``conebot ik-compare --n 1`` took 5.7 CPU s so, and CPU seconds grow on a
machine whose cores are shared (a CI run under a load of 11 failed an early fuzz example with
9 s here; its output was not kept, this bound is the likely cause)."""
HANG_WALL_S = 120
"""... or waiting longer than this on the wall clock (a loaded machine is slow, not hung)."""

_BASE = settings(
    derandomize=True,
    deadline=None,  # a hang is HANG_S of CPU (measured per example), not wall time on a loaded box
    phases=(Phase.explicit, Phase.reuse, Phase.generate),
    suppress_health_check=list(HealthCheck),
    report_multiple_bugs=True,
    print_blob=False,
    database=None,
)


def fuzz(max_examples: int) -> settings:
    """The shared fuzz settings with this test's share of the example budget."""
    return settings(_BASE, max_examples=max_examples)


class HangError(Exception):
    """An example ran past HANG_S seconds."""


def _raise_constant(token: str) -> Any:
    raise ValueError(f"non-strict JSON token {token}")


def run(argv: list[str], stdin: str = "") -> tuple[int, str, str]:
    """``main(argv)`` with captured stdout/stderr (warnings written to stderr, as a terminal
    would show them); returns (exit code, stdout, stderr). Raises HangError after HANG_S s."""
    out, err = io.StringIO(), io.StringIO()

    def on_alarm(signum: int, frame: Any) -> None:
        raise HangError(f"{argv!r} ran longer than {HANG_S} CPU s or {HANG_WALL_S} s")

    # CPU time, not the wall clock: a loaded machine must not fail an example (a spin hang
    # burns CPU); a blocked one (a read that never returns) is caught by the wall alarm
    old = signal.signal(signal.SIGALRM, on_alarm)
    old_prof = signal.signal(signal.SIGPROF, on_alarm)
    signal.setitimer(signal.ITIMER_PROF, HANG_S)
    signal.alarm(HANG_WALL_S)
    old_stdin = sys.stdin
    sys.stdin = io.StringIO(stdin)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = main(argv)
                except SystemExit as exc:
                    code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    finally:
        signal.alarm(0)
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGALRM, old)
        signal.signal(signal.SIGPROF, old_prof)
        sys.stdin = old_stdin
    text = err.getvalue() + "".join(
        warnings.formatwarning(w.message, w.category, w.filename, w.lineno) for w in caught
    )
    return code, out.getvalue(), text


def verdict(
    argv: list[str], stdin: str = "", *, catch: bool = False
) -> tuple[int | None, str | None]:
    """Run ``argv``; (exit code, None) when the promise holds, else (code, what broke).
    An exception escaping ``main`` (or HangError) propagates unless ``catch``."""
    try:
        code, out, err = run(argv, stdin)
    except Exception as exc:  # anything but SystemExit escaping main is a bug
        if not catch:
            raise
        return None, f"uncaught {type(exc).__name__}: {exc}"
    if code not in (0, 1, 2):
        return code, f"exit code {code}"
    lines = [ln for ln in err.split("\n") if ln.strip()]
    if code in (1, 2):
        if argv[:1] == ["serve"] and code == 1:
            bad = [ln for ln in lines if not ln.startswith("conebot serve:")]
            if not lines or bad:
                return code, f"serve stderr: {lines[:3]!r}"
        elif len(lines) != 1:
            return code, f"stderr has {len(lines)} lines: {lines[:2]!r} ... {lines[-1:]!r}"
    if "--json" in argv and (code == 0 or (code == 1 and out.strip())):
        try:
            json.loads(out, parse_constant=_raise_constant)
        except ValueError as exc:
            return code, f"--json output is not strict JSON ({exc})"
    return code, None


COLLECT = os.environ.get("CONEBOT_FUZZ_COLLECT")
"""Set to a file name to record every failing example there instead of failing the test on
the first one (a survey mode for bug hunting; the test then passes)."""


def check(argv: list[str], stdin: str = "") -> None:
    """Run ``argv`` and assert the command line's promise (see the module docstring)."""
    code, problem = verdict(argv, stdin, catch=bool(COLLECT))
    note = event if currently_in_test_context() else (lambda _: None)
    note(f"exit {code}")
    if problem is None:
        return
    note("FAIL " + problem.split(":")[0].split(" (")[0])
    if COLLECT:
        with open(COLLECT, "a", encoding="utf-8") as fh:
            fh.write(json.dumps({"argv": argv, "exit": code, "problem": problem[:600]}) + "\n")
        return
    raise AssertionError(f"{problem}\n  argv = {argv!r}")


# ---------------------------------------------------------------------------------------------
# vocabulary

GOOD_NUMS = ["0", "0.3", "-0.5", "1", "45", "-90", "1e-3", "0.7"]
BAD_NUMS = [
    "nan",
    "inf",
    "-inf",
    "-nan",
    "1e308",
    "-1e308",
    "1e-300",
    "-0",
    "1_000",
    "0x10",
    "",
    " 1 ",
    "abc",
    "1e400",
    "9" * 400,
    "-x",
    "--",
    "\u0663",
    "1e5",
]
NUMS = GOOD_NUMS + BAD_NUMS
EXTREME_NUMS = ["1e308", "-1e308", "1e300", "1e-300", "-0", "0"]
FLAVORS = [
    "vanilla",
    "chocolate",
    "mango",
    "MANGO",
    " vanilla ",
    "pistachio",
    "",
    "-x",
    "vanilla\u2028",
    "vanilla,mango",
    "van\nilla",
]
SPHERES = [
    "0.45,-3,0.35:0.45,3,0.35:0.15:0:4",  # the documented example
    "-1,1,2.5:0.5,1,2.5:0.25:0:20",
    "1.4,0,0.6:1.4,0,0.6:0.3:0:100",  # standing on the arm's path
    "0,0,1:1,0,1:0.2:0:1e300",  # absurdly long track
    "0,-1e300,1:0,1e300,1:0.2:0:1",  # absurdly fast
    "0,0,1:1,0,1:0.2:0:1e-300",  # absurdly short
    "1e308,1e308,1e308:-1e308,-1e308,-1e308:0.1:0:1",
    "0,0,1:1,0,1:1e300:0:10",  # huge radius
    "0,0,1:1,0,1:-1:0:10",
    "0,0,1:1,0,1:nan:0:10",
    "0,0,1:1,0,1:0.1:2:1",
    "0,0,1:1,0,1:0.1:1",
    "",
    "0,0:1,0,1:0.1:0:1",
    " 0 , 0 , 1 : 1 , 0 , 1 : 0.1 : 0 : 10 ",
]
SIZES = ["64x64", "80x60", "0x0", "10x10x10", "1_00x1_00", "-100x100", "abc", "", "99999x64"]


def _shipped(name: str) -> str:
    from importlib import resources

    return resources.files("conebot.data").joinpath(f"{name}.toml").read_text("utf-8")


CELL_EDITS: dict[str, tuple[str, str, str]] = {
    # name: (shipped base, text to replace, replacement)
    "ok_default": ("default", "", ""),
    "ok_compact": ("compact", "", ""),
    "cell_int": ("default", "[cell]\n", "cell = 5\n[cellx]\n"),
    "arm_aot": ("default", "[arm]\n", "[[arm]]\n"),
    "d1_str": ("default", "d1_m = 1.0", 'd1_m = "1.0"'),
    "d1_nan": ("default", "d1_m = 1.0", "d1_m = nan"),
    "all_huge": ("default", "a2_m = 1.0\na3_m = 1.0", "a2_m = 1e300\na3_m = 1e300"),
    "acc_tiny": ("default", "acceleration_max_deg_s2 = 10.0", "acceleration_max_deg_s2 = 1e-300"),
    "acc_huge": ("default", "acceleration_max_deg_s2 = 10.0", "acceleration_max_deg_s2 = 1e300"),
    "jerk_tiny": (
        "default",
        "acceleration_max_deg_s2 = 10.0",
        "acceleration_max_deg_s2 = 10.0\njerk_max_deg_s3 = 1e-300",
    ),
    "jerk_huge": (
        "default",
        "acceleration_max_deg_s2 = 10.0",
        "acceleration_max_deg_s2 = 10.0\njerk_max_deg_s3 = 1e300",
    ),
    "name_newline": (
        "default",
        'name = "default"\nmax_cycle_s = 60.0',
        'name = "a\\nb"\nmax_cycle_s = 1.0',
    ),
    "dwell_huge": ("default", "max_cycle_s = 60.0", "max_cycle_s = 1e308"),
    "link_huge": ("default", "link_radius_m = [0.08, 0.06, 0.05, 0.04]", "link_radius_m = 1e300"),
    "ssm_tick_tiny": ("default", "sensing_range_m = 13.5", "tick_s = 1e-300"),
    "cone_accel_tiny": ("compact", "cone_accel_max_mps2 = 2.5", "cone_accel_max_mps2 = 1e-300"),
    "compact_vel_tiny": ("compact", "velocity_max_deg_s = 180.0", "velocity_max_deg_s = 1e-300"),
    "gamma_bool": ("default", "gamma_deg = 45.0", "gamma_deg = true"),
    "branch_bad": (
        "compact",
        "position_m = [0.32, 0.18, 0.30]",
        'position_m = [0.32, 0.18, 0.30]\nbranch = "sideways"',
    ),
}

TRACKS: dict[str, bytes] = {
    "good": b"t,x,y,z\n0,0.45,-3,0.35\n4,0.45,3,0.35\n",
    "nonutf8": b"t,x,y,z\n0,0.45,-3,0.35\n4,0.45,3,0.35\xff\n",
    "nan": b"0,nan,0,1\n1,0,0,1\n",
    "decreasing": b"0,0,0,1\n2,0,0,1\n1,0,0,1\n",
    "giant_field": b"0," + b"1" * 200_000 + b",0,1\n1,0,0,1\n",
    "fast": b"0,0,-1e300,1\n1e-300,0,1e300,1\n",
    "long_time": b"0,0,0,1\n1e300,1,0,1\n",
    "three_cols": b"0,0,0\n1,0,0\n",
    "empty": b"",
}

ORDERS: dict[str, bytes] = {
    "good": b"vanilla\nchocolate mango\n",
    "comments": b"# hello\nvanilla # one\n\n   \nmango,chocolate\n",
    "controls": (
        "vanilla\x0cmango\nchocolate\x0bmango\nvanilla\x85mango\nmango\u2028vanilla\n"
    ).encode(),
    "bad": b"pistachio\nvanilla vanilla vanilla vanilla\nvanilla\n",
    "nonutf8": b"vanilla\n\xffmango\n",
    "bom": "\ufeffvanilla\n".encode(),
    "empty": b"",
    "cell_name": b"vanilla\n",
}


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Input files of every kind, and output paths good and bad, in one temporary folder."""
    root = tmp_path_factory.mktemp("fuzz")
    cells = {}
    for name, (base, old, new) in CELL_EDITS.items():
        text = _shipped(base)
        if old:
            assert old in text, (name, old)
            text = text.replace(old, new, 1)
        if name == "dwell_huge":
            text = text.replace("dwell_s = 3.0", "dwell_s = 1e300")
        p = root / f"{name}.toml"
        p.write_text(text, "utf-8")
        cells[name] = str(p)
    (root / "nonutf8.toml").write_bytes(_shipped("default").encode().replace(b"seed", b"s\xffd"))
    cells["nonutf8"] = str(root / "nonutf8.toml")
    tracks = {}
    for name, data in TRACKS.items():
        (root / f"{name}.csv").write_bytes(data)
        tracks[name] = str(root / f"{name}.csv")
    orders = {}
    for name, data in ORDERS.items():
        (root / f"{name}.txt").write_bytes(data)
        orders[name] = str(root / f"{name}.txt")
    (root / "a_file").write_text("x")
    (root / "dir.png").mkdir()
    long = str(root / ("a" * 300))  # one component over NAME_MAX: ENAMETOOLONG
    bad_paths = ["", str(root), str(root / "missing" / "x"), str(root / "a_file" / "x"), long, "-x"]
    cell_names = [
        "default",
        "compact",
        "nonexistent",
        *cells.values(),
        *bad_paths[:5],
        str(root / "a_file"),
    ]
    return {
        "root": root,
        "cell": cells,
        "cells": cell_names,
        "arms": [*cells.values(), *bad_paths[:5]],
        "tracks": [*tracks.values(), *bad_paths[:5]],
        "orders": ["-", *orders.values(), *bad_paths[:5]],
        "csv": [str(root / "out.csv"), *(p + ".csv" for p in bad_paths), "/", str(root)],
        "images": [
            str(root / "out.png"),
            str(root / "out.svg"),
            str(root / "dir.png"),
            str(root / "out.txt"),
            str(root / "noext"),
            *(p + ".png" for p in bad_paths),
        ],
        "stdin": ORDERS["good"].decode() + "pistachio\n",
    }


def pick(data: st.DataObject, values: list[str], label: str) -> str:
    return data.draw(st.sampled_from(values), label=label)


def pick_list(data: st.DataObject, values: list[list[str]], label: str) -> list[str]:
    return data.draw(st.sampled_from(values), label=label)


def draw_argv(
    data: st.DataObject,
    cmd: str,
    positional: list[str],
    chunks: list[list[str]],
    max_chunks: int = 3,
    prefix: list[str] | None = None,
    good: list[list[str]] | None = None,
) -> list[str]:
    """``cmd`` + positional values + some option chunks, in a drawn order; chunks from
    ``good`` (sensible options) are drawn three times as often as from ``chunks``."""
    any_chunk = st.sampled_from(chunks)
    chunk = st.one_of(*[st.sampled_from(good)] * 3, any_chunk) if good else any_chunk
    opts = data.draw(st.lists(chunk, max_size=max_chunks), label="options")
    flat = [w for c in opts for w in c]
    argv = [cmd, *(prefix or []), *positional, *flat]
    if data.draw(st.booleans(), label="options first"):
        argv = [cmd, *(prefix or []), *flat, *positional]
    return argv


def numbers(data: st.DataObject, n: int, label: str) -> list[str]:
    """Mostly ``n`` good numbers; often one or all hostile finite extremes; sometimes a
    wrong count or anything from the vocabulary."""
    exact = st.lists(st.sampled_from(GOOD_NUMS), min_size=n, max_size=n)
    one_bad = st.tuples(exact, st.integers(0, n - 1), st.sampled_from(BAD_NUMS)).map(
        lambda t: [*t[0][: t[1]], t[2], *t[0][t[1] + 1 :]]
    )
    extreme = st.lists(st.sampled_from(EXTREME_NUMS), min_size=n, max_size=n)
    anything = st.lists(st.sampled_from(NUMS), max_size=n + 2)
    return data.draw(st.one_of(exact, one_bad, one_bad, extreme, anything), label=label)


def flavors(data: st.DataObject) -> list[str]:
    """Mostly a valid order of 1..3 flavors; sometimes anything from the vocabulary."""
    valid = st.lists(st.sampled_from(FLAVORS[:3]), min_size=1, max_size=3)
    anything = st.lists(st.sampled_from(FLAVORS), max_size=4)
    return data.draw(st.one_of(valid, valid, anything), label="flavors")


def model_chunks(files: dict[str, Any]) -> list[list[str]]:
    return [["--cell", c] for c in files["cells"]] + [["--arm", a] for a in files["arms"]]


NONSENSE = [
    ["--law", "jerk"],
    ["--ssm"],
    ["--csv", "x.csv"],
    ["--sphere", SPHERES[0]],
    ["--size", "64x64"],
    ["--frames"],
    ["--n", "3"],
    ["--json"],
    ["--deg"],
]


# ---------------------------------------------------------------------------------------------
# one test per command


@fuzz(25)
@given(data=st.data())
@pytest.mark.parametrize("cmd", ["fk", "jacobian"])
def test_fk_jacobian(files: dict[str, Any], cmd: str, data: st.DataObject) -> None:
    good = [["--deg"], ["--json"], ["--cell", "compact"], ["--arm", files["cell"]["ok_default"]]]
    chunks = [*model_chunks(files), *NONSENSE]
    check(draw_argv(data, cmd, numbers(data, 4, "q"), chunks, good=good))


@fuzz(25)
@given(data=st.data())
def test_singularity(files: dict[str, Any], data: st.DataObject) -> None:
    good = [["--deg"], ["--json"], ["--paper-table"], ["--cell", "compact"]]
    chunks = [*model_chunks(files), *NONSENSE]
    check(draw_argv(data, "singularity", numbers(data, 4, "q"), chunks, good=good))


@fuzz(5)
@given(data=st.data())
def test_symbolic(data: st.DataObject) -> None:
    good = [["--latex"], ["--jacobian"]]
    check(draw_argv(data, "symbolic", [], [["--json"], ["0"], ["--deg"]], good=good))


@fuzz(30)
@given(data=st.data())
def test_ik(files: dict[str, Any], data: st.DataObject) -> None:
    methods = [["--method", m] for m in ("closed-form", "lm", "paper")]
    q0 = [
        ["--q0", *q]
        for q in (
            ["0"] * 4,
            ["10", "20", "30", "0"],
            ["1e308"] * 4,
            ["nan", "0", "0", "0"],
            ["0", "0"],
            [],
        )
    ]
    targets = [
        ["0.5", "0.2", "1.3"],
        ["1e300", "1e300", "1e300"],
        ["0", "0", "2"],
        ["0.6", "0.6", "0.6"],
        ["0.5", "0.2", "1e308"],
        ["0.3", "-0.1", "0.3"],
    ]
    p = pick_list(data, targets, "p") if data.draw(st.booleans()) else numbers(data, 3, "p")
    good = [*methods, *q0[:3], ["--deg"], ["--json"], ["--cell", "compact"]]
    chunks = [["--method", "x"], *q0, *model_chunks(files), *NONSENSE]
    check(draw_argv(data, "ik", p, chunks, good=good))


@pytest.mark.slow  # ~20 s: each example compares the IK methods
@fuzz(15)
@given(data=st.data())
def test_ik_compare(files: dict[str, Any], data: st.DataObject) -> None:
    n = ["1", "2", "3", "0", "-1", "100001", "1e3", "nan", "1_0", "", "0x5"]
    seeds = ["0", "1", "-1", "9223372036854775807", "9223372036854775808", "1e3", "nan"]
    good = [["--json"], ["--seed", "1"], ["--cell", "compact"]]
    chunks = [
        *(["--n", v] for v in n),
        *(["--seed", s] for s in seeds),
        *model_chunks(files),
        ["--deg"],
        ["0"],
    ]
    # always give a small --n first: the default (10000) takes seconds
    prefix = ["--n", pick(data, ["1", "2"], "n")]
    check(draw_argv(data, "ik-compare", [], chunks, prefix=prefix, good=good))


def _people(files: dict[str, Any]) -> list[list[str]]:
    return [
        *(["--sphere", s] for s in SPHERES),
        *(["--track", t, "--radius", "0.2"] for t in files["tracks"]),
        *(["--radius", r] for r in ("0.2", "-1", "nan", "11")),
    ]


@fuzz(40)
@given(data=st.data())
def test_order(files: dict[str, Any], data: st.DataObject) -> None:
    good = [
        ["--json"],
        ["--ssm"],
        ["--cell", "compact"],
        ["--law", "trapezoid"],
        ["--csv", files["csv"][0]],
        ["--sphere", SPHERES[0]],
        ["--cell", "default"],
    ]
    chunks = [
        *(["--cell", c] for c in files["cells"]),
        *(["--law", law] for law in ("bang-bang", "jerk", "x")),
        *(["--csv", p] for p in files["csv"]),
        *(["--dt", d] for d in ("0.1", "0", "-1", "nan", "inf", "1e-300", "1e308", "1_0")),
        *_people(files),
        ["--obstacle", SPHERES[0]],
        ["--fps", "10"],
        ["--speed", "2"],
        ["--size", "64x64"],
        ["--arm", files["arms"][0]],
    ]
    check(draw_argv(data, "order", flavors(data), chunks, max_chunks=4, good=good))


@fuzz(20)
@given(data=st.data())
def test_serve(files: dict[str, Any], data: st.DataObject) -> None:
    source = data.draw(st.lists(st.sampled_from(files["orders"]), max_size=2), label="file")
    good = [["--json"], ["--cell", "compact"], ["--law", "jerk"]]
    chunks = [
        *(["--cell", c] for c in files["cells"]),
        *(["--law", law] for law in ("bang-bang", "x")),
        ["--ssm"],
    ]
    check(draw_argv(data, "serve", source, chunks, good=good), stdin=files["stdin"])


@fuzz(25)
@given(data=st.data())
def test_collide(files: dict[str, Any], data: st.DataObject) -> None:
    good = [
        ["--json"],
        ["--cell", "compact"],
        *(["--sphere", s] for s in SPHERES[:3]),
        ["--track", files["tracks"][0], "--radius", "0.2"],
    ]
    chunks = [
        *(["--cell", c] for c in files["cells"]),
        *_people(files),
        ["--law", "jerk"],
        ["--obstacle", SPHERES[0]],
        ["--ssm"],
    ]
    check(draw_argv(data, "collide", flavors(data), chunks, max_chunks=4, good=good))


@fuzz(20)
@given(data=st.data())
def test_show(files: dict[str, Any], data: st.DataObject) -> None:
    good = [["--frames"], ["--deg"], ["--cell", "compact"]]
    chunks = [
        *(["-o", p] for p in files["images"]),
        *(["--size", s] for s in SIZES),
        *(["--cell", c] for c in files["cells"]),
        ["--json"],
        ["--arm", files["arms"][0]],
    ]
    out = ["-o", pick(data, files["images"][:2], "output"), "--size", "64x64"]
    check(draw_argv(data, "show", numbers(data, 4, "q"), chunks, prefix=out, good=good))


@fuzz(10)
@given(data=st.data())
def test_workspace(files: dict[str, Any], data: st.DataObject) -> None:
    chunks = [
        *(["-o", p] for p in files["images"]),
        *(["--size", s] for s in SIZES),
        *(["--cell", c] for c in files["cells"]),
        ["--json"],
        ["0"],
    ]
    out = ["-o", pick(data, files["images"][:2], "output"), "--size", "64x64"]
    good = [["--cell", "compact"], ["--size", "80x60"]]
    check(draw_argv(data, "workspace", [], chunks, max_chunks=2, prefix=out, good=good))


# ---------------------------------------------------------------------------------------------
# one representative of each root cause found by hand (see findings.md); the random search
# above rarely combines the exact ingredients. Keys name the file via files["cell"][...] etc.

KNOWN: dict[str, list[str]] = {
    "angle-sum-overflow": ["fk", "0", "1e308", "1e308", "0"],
    "lm-far-target": ["ik", "1e300", "1e300", "1e300", "--method", "lm"],
    "paper-far-target": ["ik", "0.5", "0.2", "1e308", "--method", "paper"],
    "long-image-path": ["show", "0", "0", "0", "0", "-o", "{long}.png", "--size", "64x64"],
    "track-not-utf8": ["collide", "vanilla", "--track", "{track:nonutf8}", "--radius", "0.2"],
    "track-giant-field": [
        "collide",
        "vanilla",
        "--track",
        "{track:giant_field}",
        "--radius",
        "0.2",
    ],
    "ruckig-tiny-jerk": ["order", "vanilla", "--cell", "{cell:jerk_tiny}"],
    "collide-huge-dwell": [
        "collide",
        "vanilla",
        "--cell",
        "{cell:dwell_huge}",
        "--sphere",
        "0.45,-3,0.35:0.45,3,0.35:0.15:0:4",
    ],
    "warnings-then-error": ["order", "vanilla", "--cell", "{cell:all_huge}"],
    "newline-in-cell-name": ["order", "vanilla", "--cell", "{cell:name_newline}"],
    "newline-in-flavor": ["order", "vanilla", "mango", "chocolate", "van\nilla"],
    "cone-accel-tiny": ["order", "vanilla", "--cell", "{cell:cone_accel_tiny}"],
    "hang-collide-short-sphere": ["collide", "vanilla", "--sphere", "0,0,1:1,0,1:0.2:0:1e-300"],
    "hang-collide-huge-links": ["collide", "vanilla", "--cell", "{cell:link_huge}"],
    "hang-ssm-long-sphere": [
        "order",
        "vanilla",
        "--cell",
        "compact",
        "--ssm",
        "--sphere",
        "0,0,1:1,0,1:0.2:0:1e300",
    ],
    "hang-ssm-tiny-tick": ["order", "vanilla", "--cell", "{cell:ssm_tick_tiny}", "--ssm"],
}


def _resolve(word: str, files: dict[str, Any]) -> str:
    if word.startswith("{cell:"):
        return str(Path(files["cell"][word[6:-1]]))
    if word.startswith("{track:"):
        return str(Path(files["root"]) / f"{word[7:-1]}.csv")
    return word.replace("{long}", str(Path(files["root"]) / ("a" * 300)))


@pytest.mark.parametrize("name", list(KNOWN))
def test_known_cases(files: dict[str, Any], name: str) -> None:
    check([_resolve(w, files) for w in KNOWN[name]])
