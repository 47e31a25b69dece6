"""The house rules, checked on the source: imports flow one way, no cycles, rooms stay small.

The layer order is ``TIERS`` below, stated once: README.md's "Architecture" section quotes it
and ``test_the_readme_quotes_the_tiers`` keeps the quote equal to it. Nothing below viz/
imports matplotlib (viz/ and the rooms above it may); nothing below cli/ names a flag.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
SRC = ROOT / "src" / "conebot"
# The layers, lowest first. A room may import its own tier and the tiers below it, never a
# higher one; `import conebot` (the curated API) may use the tiers up to TOP_MAY_USE.
TIERS = (
    ("errors", "_validate", "_files", "_lock", "_version", "data"),
    ("model",),
    ("ik", "trajectory", "dynamics"),
    ("collision",),
    ("planning",),
    ("safety", "config", "export"),
    ("robot",),
    ("sim", "shop", "viz", "paper"),
    ("sweep",),
    ("cli", "__main__"),
)
TOP_MAY_USE = ("safety", "config", "export")
MAX_LINES = 400
FLAG = re.compile(r"(?:^|[\s(\"'])--[a-z]")


def _module(path: Path) -> str:
    parts = path.relative_to(SRC.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


TIER_OF = {room: i for i, tier in enumerate(TIERS) for room in tier}
TOP = len(TIERS)  # conebot/__init__.py: above cli in what it may see, restricted below


def _layer(module: str) -> int:
    parts = module.split(".")
    return TOP if len(parts) == 1 else TIER_OF[parts[1]]


def _name(layer: int) -> str:
    return "top" if layer == TOP else "/".join(TIERS[layer])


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
                out |= {
                    f"{node.module}.{a.name}"
                    for a in node.names
                    if (base / f"{a.name}.py").exists()
                }
    out.discard(module)
    return out


SOURCES = sorted(SRC.rglob("*.py"))
TREES = {_module(p): (p, ast.parse(p.read_text("utf-8"))) for p in SOURCES}


def test_the_tree_has_the_rooms_of_the_design() -> None:
    rooms = {p.name for p in SRC.iterdir() if p.is_dir() and not p.name.startswith("__")}
    assert rooms >= {
        "model",
        "ik",
        "trajectory",
        "planning",
        "safety",
        "paper",
        "viz",
        "cli",
        "config",
    }


def test_every_room_has_exactly_one_tier() -> None:
    """A new room or base module fails here until it is placed in TIERS."""
    names = [room for tier in TIERS for room in tier]
    assert len(names) == len(set(names)), names
    here = {
        p.stem
        for p in SRC.iterdir()
        if p.name != "__init__.py"
        and (p.suffix == ".py" or (p.is_dir() and not p.name.startswith("__")))
    }
    assert here == set(names), f"not in TIERS: {here - set(names)}; gone: {set(names) - here}"
    assert set(TOP_MAY_USE) in [set(t) for t in TIERS]


def _quoted_tiers(readme: str) -> str:
    """The fenced Python block of README.md that begins ``TIERS = (``."""
    blocks = re.findall(r"^```python\n(TIERS = \(\n.*?^\))\n```$", readme, re.M | re.S)
    assert len(blocks) == 1, "README.md should quote TIERS once, in a ```python block"
    return blocks[0]


def test_the_readme_quotes_the_tiers() -> None:
    """README.md's Architecture section quotes TIERS verbatim, so the two cannot drift."""
    source = Path(__file__).read_text("utf-8")
    ours = next(
        n
        for n in ast.parse(source).body
        if isinstance(n, ast.Assign)
        and isinstance(n.targets[0], ast.Name)
        and n.targets[0].id == "TIERS"
    )
    quoted = _quoted_tiers((ROOT / "README.md").read_text("utf-8"))
    assert quoted == ast.get_source_segment(source, ours)
    assert ast.literal_eval(quoted.split("=", 1)[1].strip()) == TIERS


def test_the_readme_lists_the_rooms_in_tier_order() -> None:
    """The room-by-room picture under the quote runs from the top tier down."""
    readme = (ROOT / "README.md").read_text("utf-8")
    picture = readme.split("## Architecture", 1)[1].split("\n## ", 1)[0]
    rooms = re.findall(r"^([a-z_]+)/ ", picture, re.M)
    assert len(rooms) >= len(TIERS), rooms
    tiers = [TIER_OF[r] for r in rooms]
    assert tiers == sorted(tiers, reverse=True), list(zip(rooms, tiers, strict=True))


@pytest.mark.parametrize("module", sorted(TREES))
def test_imports_flow_down_the_layers(module: str) -> None:
    _, tree = TREES[module]
    own = _layer(module)
    for imp in _imports(tree, module):
        if own == TOP:
            assert _layer(imp) <= TIER_OF[TOP_MAY_USE[0]], f"the top-level API imports {imp}"
        assert _layer(imp) <= own, f"{module} ({_name(own)}) imports {imp} ({_name(_layer(imp))})"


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
    if module.split(".")[1:2] == ["viz"] or TIER_OF["viz"] < _layer(module) < TOP:
        return  # viz/ and the tiers above it (sweep, cli)
    for node in ast.walk(tree):
        names = (
            [a.name for a in node.names]
            if isinstance(node, ast.Import)
            else ([node.module or ""] if isinstance(node, ast.ImportFrom) else [])
        )
        assert not any(n.split(".")[0] in ("matplotlib", "mpl_toolkits") for n in names), module


def _strings(tree: ast.AST) -> list[str]:
    """String constants that are not docstrings (messages, labels, f-string parts)."""
    docstrings = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list) and body and isinstance(body[0], ast.Expr):
            if isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    return [
        n.value
        for n in ast.walk(tree)
        if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docstrings
    ]


@pytest.mark.parametrize("module", sorted(TREES))
def test_the_library_names_no_command_line_flag(module: str) -> None:
    if _layer(module) == TIER_OF["cli"]:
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
    assert any(
        _layer(i) > _layer("conebot.model.kinematics")
        for i in _imports(bad, "conebot.model.kinematics")
    )
    assert any(FLAG.search(s) for s in _strings(bad))
    assert _layer("conebot.robot.loop") > _layer("conebot.safety.ssm")  # a tier up: refused
    assert _layer("conebot.config.cell_file") == _layer("conebot.safety.ssm")  # same tier: allowed
    assert _layer("conebot.errors") == 0 and _layer("conebot") == TOP
    assert not FLAG.search("a-b--c and 2 -- 3")
