"""The API site's generator (docs/conf.py): one page per subpackage, found in the tree.

The site itself is built in strict mode by ``.ci/run`` (``sphinx -n -W``); these tests show the
page list comes from the package tree (a room added later gets its page) and that plain-text
docstrings (``|Δq|``) are read as written. They need the ``docs`` extra.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")

ROOT = Path(__file__).parents[1]


def _conf() -> ModuleType:
    spec = importlib.util.spec_from_file_location("docs_conf", ROOT / "docs" / "conf.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _touch(path: Path, text: str = '"""Doc."""\n') -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, "utf-8")


def test_a_room_added_later_gets_its_page_without_editing_a_list(tmp_path: Path) -> None:
    conf = _conf()
    package = tmp_path / "src" / "conebot"
    for rel in (
        "__init__.py",
        "errors.py",
        "_validate.py",
        "__main__.py",
        "sweep/__init__.py",
        "sweep/grid.py",
        "sweep/_cache.py",
        "sweep/deep/__init__.py",
        "sweep/deep/x.py",
        "sweep/__main__.py",
        "_private/__init__.py",
        "_private/y.py",
    ):
        _touch(package / rel)
    (package / "notes").mkdir()  # a folder without __init__.py is not a subpackage
    out = tmp_path / "api"
    assert conf.write_api_pages(package, out) == ["conebot", "conebot.sweep"]
    assert sorted(p.name for p in out.iterdir()) == ["conebot.rst", "conebot.sweep.rst"]
    sweep = (out / "conebot.sweep.rst").read_text("utf-8")
    modules = [line.split()[-1] for line in sweep.splitlines() if "automodule" in line]
    assert modules == [
        "conebot.sweep",
        "conebot.sweep.deep",
        "conebot.sweep.deep.x",
        "conebot.sweep.grid",
    ]
    top = (out / "conebot.rst").read_text("utf-8")
    assert [ln.split()[-1] for ln in top.splitlines() if "automodule" in ln] == [
        "conebot",
        "conebot.errors",
    ]
    assert ":func:`plan_order <conebot.planning.planner.plan_order>`" in top


def test_the_real_tree_has_one_page_per_public_subpackage(tmp_path: Path) -> None:
    conf = _conf()
    package = ROOT / "src" / "conebot"
    rooms = sorted(
        f"conebot.{p.parent.name}"
        for p in package.glob("*/__init__.py")
        if not p.parent.name.startswith("_")
    )
    assert {"conebot.model", "conebot.planning", "conebot.cli"} <= set(rooms)
    assert conf.write_api_pages(package, tmp_path / "api") == ["conebot", *rooms]


def test_bars_in_plain_text_docstrings_are_absolute_values_not_substitutions() -> None:
    conf = _conf()
    lines = [
        "T = max_j 2·sqrt(|Δq_j| / a_j), ``|x|`` and `|y|` stay literal.",
        "",
        "Example::",
        "",
        "    |kept| in a literal block",
        "",
        ">>> abs(-1)  # |doctest| untouched",
        "After |the block|.",
    ]
    conf._plain_bars(None, "function", "f", None, None, lines)
    assert lines == [
        r"T = max_j 2·sqrt(\|Δq_j\| / a_j), ``|x|`` and `|y|` stay literal.",
        "",
        "Example::",
        "",
        "    |kept| in a literal block",
        "",
        ">>> abs(-1)  # |doctest| untouched",
        r"After \|the block\|.",
    ]
