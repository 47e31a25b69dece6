"""The house rules, checked on the source: imports flow one way, no cycles, rooms stay small.

Layers, lowest first: the base (errors, _validate, _files) ← model ← ik ← trajectory ←
dynamics ← planning ← config ← safety ← paper ← export ← robot ← sim ← viz ← sweep ← shop ← cli; the
top-level ``__init__`` may use anything below paper. Nothing below viz/ and cli/ imports
matplotlib; nothing below cli/ names a flag.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).parents[1] / "src" / "conebot"
LAYERS = ("base", "model", "ik", "trajectory", "dynamics", "planning", "config", "safety",
          "paper", "export", "robot", "sim", "viz", "sweep", "shop", "cli", "top")  # fmt: skip
MAX_LINES = 400
FLAG = re.compile(r"(?:^|[\s(\"'])--[a-z]")


def _module(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:
        return LAYERS.index("top")
    room = parts[1]
    if room in ("errors", "_validate", "_files", "_lock", "_version", "data"):
        return LAYERS.index("base")
    if room == "__main__":  # `python -m conebot`: the command line's second door
        return LAYERS.index("cli")
    return LAYERS.index(room)


def _imports(tree: ast.AST, module: str) -> set[str]:
    """Every conebot module imported anywhere in the file (function-level imports too)."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("conebot")}
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module.startswith("conebot"):
                out.add(node.module)
                # `from conebot.cli import ik` imports the module conebot.cli.ik
                base = SRC.parent / node.module.replace(".", "/")
                out |= {f"{node.module}.{a.name}" for a in node.names
                        if (base / f"{a.name}.py").exists()}  # fmt: skip
    out.discard(module)
    return out


SOURCES = sorted(SRC.rglob("*.py"))
TREES = {_module(p): (p, ast.parse(p.read_text("utf-8"))) for p in SOURCES}


def test_the_tree_has_the_rooms_of_the_design() -> None:
    rooms = {p.name for p in SRC.iterdir() if p.is_dir() and not p.name.startswith("__")}
    assert rooms >= {"model", "ik", "trajectory", "planning", "safety", "paper", "viz", "cli",
                     "config"}  # fmt: skip


@pytest.mark.parametrize("module", sorted(TREES))
def test_imports_flow_down_the_layers(module: str) -> None:
    _, tree = TREES[module]
    own = _layer(module)
    for imp in _imports(tree, module):
        assert _layer(imp) <= own, f"{module} ({LAYERS[own]}) imports {imp} ({LAYERS[_layer(imp)]})"
        if LAYERS[own] == "top":
            assert _layer(imp) < LAYERS.index("paper"), f"the top-level API imports {imp}"


def test_no_import_cycles() -> None:
    graph = {m: {i for i in _imports(t, m) if i in TREES} for m, (_, t) in TREES.items()}
    state: dict[str, int] = {}

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for n in graph[m]:
            if n.startswith(m + "."):  # a package importing its own submodules
                continue
            if state.get(n) == 1:
                raise AssertionError("import cycle: " + " → ".join([*stack, m, n]))
            if n not in state:
                visit(n, [*stack, m])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [])


@pytest.mark.parametrize("module", sorted(TREES))
def test_matplotlib_only_in_viz_and_cli(module: str) -> None:
    _, tree = TREES[module]
    if _layer(module) >= LAYERS.index("viz") and LAYERS[_layer(module)] != "top":
        return
    for node in ast.walk(tree):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
            [node.module or ""] if isinstance(node, ast.ImportFrom) else [])  # fmt: skip
        assert not any(n.split(".")[0] in ("matplotlib", "mpl_toolkits") for n in names), module


def _strings(tree: ast.AST) -> list[str]:
    """String constants that are not docstrings (messages, labels, f-string parts)."""
    docstrings = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr):
            if isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    return [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant)
            and isinstance(n.value, str) and id(n) not in docstrings]  # fmt: skip


@pytest.mark.parametrize("module", sorted(TREES))
def test_the_library_names_no_command_line_flag(module: str) -> None:
    if LAYERS[_layer(module)] == "cli":
        return
    _, tree = TREES[module]
    flags = [s for s in _strings(tree) if FLAG.search(s)]
    assert not flags, f"{module} names a flag in {flags}"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(SRC)))
def test_no_module_over_400_lines(path: Path) -> None:
    n = len(path.read_text("utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(SRC)} has {n} lines"


def test_the_rule_checker_catches_what_it_should() -> None:
    """The checks above can fail: an upward import, a flag and matplotlib are caught."""
    bad = ast.parse("from conebot.viz.render import plot_arm\nx = 'use --sphere'\n")
    assert any(_layer(i) > _layer("conebot.model.kinematics")
               for i in _imports(bad, "conebot.model.kinematics"))  # fmt: skip
    assert any(FLAG.search(s) for s in _strings(bad))
    assert not FLAG.search("a-b--c and 2 -- 3")
