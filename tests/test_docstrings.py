"""Every public module, function, class and method has a docstring: the API site is made of them.

Public: a module none of whose path parts starts with ``_`` (``__init__`` aside), and in it a
name that does not start with ``_``; methods of public classes, properties included; dunder
methods and ``@overload`` stubs aside. Read from the source with ``ast``, so a subpackage that
arrives later is checked without being listed. The docs build (``sphinx -n -W``, in ``.ci/run``)
checks the other half: that every cross-reference in those docstrings resolves.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).parents[1] / "src"
PACKAGE = SRC / "conebot"


def _public_module(path: Path) -> bool:
    parts = path.relative_to(SRC).with_suffix("").parts
    return not any(p.startswith("_") for p in parts if p not in ("__init__", "__main__"))


def _is_overload(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    return any(
        (isinstance(d, ast.Name) and d.id == "overload")
        or (isinstance(d, ast.Attribute) and d.attr == "overload")
        for d in node.decorator_list
    )


def _top_level(body: list[ast.stmt]) -> Iterator[ast.stmt]:
    """Statements of a body, looking into ``if``/``try`` blocks (definitions made there count)."""
    for node in body:
        if isinstance(node, ast.If):
            yield from _top_level(node.body + node.orelse)
        elif isinstance(node, ast.Try):
            yield from _top_level(node.body + node.orelse + node.finalbody)
        else:
            yield node


def undocumented(tree: ast.Module, module: str) -> list[str]:
    """Dotted names of the public definitions in ``tree`` that have no docstring."""
    missing = [] if ast.get_docstring(tree) else [f"{module} (module docstring)"]

    def visit(body: list[ast.stmt], prefix: str) -> None:
        for node in _top_level(body):
            if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                continue
            if node.name.startswith("_"):
                continue
            if not isinstance(node, ast.ClassDef) and _is_overload(node):
                continue
            if not ast.get_docstring(node):
                missing.append(f"{prefix}.{node.name}")
            if isinstance(node, ast.ClassDef):
                visit(node.body, f"{prefix}.{node.name}")

    visit(tree.body, module)
    return missing


SOURCES = sorted(p for p in PACKAGE.rglob("*.py") if _public_module(p))


def _dotted(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@pytest.mark.parametrize("path", SOURCES, ids=_dotted)
def test_every_public_definition_has_a_docstring(path: Path) -> None:
    missing = undocumented(ast.parse(path.read_text("utf-8")), _dotted(path))
    assert not missing, "no docstring: " + ", ".join(missing)


def test_private_modules_are_left_out_and_new_rooms_are_in() -> None:
    names = {_dotted(p) for p in SOURCES}
    assert "conebot._validate" not in names and "conebot._files" not in names
    assert {"conebot", "conebot.errors", "conebot.model.kinematics", "conebot.cli.main"} <= names
    rooms = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
    assert {n.split(".")[1] for n in names if n.count(".") >= 1} >= rooms - {"data"}


def test_the_checker_finds_what_is_missing() -> None:
    """The check can fail: each kind of undocumented public definition is caught."""
    source = '''"""Module."""
from typing import overload
def f(): pass
def _private(): pass
class C:
    def method(self): pass
    @property
    def prop(self): return 1
    def __repr__(self): return ""
    class Inner:
        """Documented."""
        def deep(self): pass
class _Hidden:
    def method(self): pass
if True:
    def g(): pass
@overload
def h(x: int) -> int: ...
def h(x):
    """Documented."""
'''
    found = undocumented(ast.parse(source), "m")
    assert found == ["m.f", "m.C", "m.C.method", "m.C.prop", "m.C.Inner.deep", "m.g"]
    assert undocumented(ast.parse("x = 1\n"), "m") == ["m (module docstring)"]


MODULE_DOCSTRING_MAX_LINES = 15
"""A module docstring's source lines, quotes included; longer explanations live in docs/."""
LONG_DOCSTRING_ALLOWED: frozenset[str] = frozenset()  # issue 26 item 5: none left


def docstring_lines(tree: ast.Module) -> int:
    """Source lines of the module's docstring, from the opening quotes to the closing ones."""
    first = tree.body[0] if tree.body else None
    if not (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        return 0
    assert first.end_lineno is not None
    return first.end_lineno - first.lineno + 1


def _long_docstrings() -> set[str]:
    limit = MODULE_DOCSTRING_MAX_LINES
    return {
        _dotted(p)
        for p in PACKAGE.rglob("*.py")
        if docstring_lines(ast.parse(p.read_text("utf-8"))) > limit
    }


def test_module_docstrings_are_short_and_the_long_ones_are_only_those_not_yet_moved() -> None:
    """Every module (private ones too) says in at most 15 lines what it is and links the docs;
    the allow-list names only modules that are still too long, so it can only shrink."""
    long = _long_docstrings()
    assert long <= LONG_DOCSTRING_ALLOWED, (
        f"over {MODULE_DOCSTRING_MAX_LINES} lines (move the "
        f"explanation to docs/ and link it): {sorted(long - LONG_DOCSTRING_ALLOWED)}"
    )
    assert LONG_DOCSTRING_ALLOWED <= long, (
        f"short now, drop from the allow-list: {sorted(LONG_DOCSTRING_ALLOWED - long)}"
    )


def test_the_docstring_length_rule_counts_source_lines() -> None:
    assert docstring_lines(ast.parse('"""One."""\n')) == 1
    assert docstring_lines(ast.parse('"""One.\n\nTwo.\n"""\nx = 1\n')) == 4
    assert docstring_lines(ast.parse("x = 1\n")) == 0
