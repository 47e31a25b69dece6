"""Sphinx configuration: the guide pages (Markdown) and an API reference built from docstrings.

Build it the way CI does (warnings are errors, every cross-reference must resolve)::

    pip install -e '.[docs]'
    python -m sphinx -b html -n -W --keep-going docs docs/_build/html

The API reference has one page per subpackage of ``src/conebot``. The pages are *generated* from
the package tree each time the docs are built (into ``docs/api/``, which is not committed), so
a subpackage added later gets its page without editing a list here.
"""

from __future__ import annotations

import importlib
import inspect
import re
import shutil
import sys
from pathlib import Path
from typing import Any

from sphinx.ext import napoleon

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = SRC / "conebot"
API = Path(__file__).resolve().parent / "api"
sys.path.insert(0, str(SRC))

import conebot  # noqa: E402  (after the path is set)

project = "conebot"
author = "the conebot authors"
copyright = f"2026, {author}"
release = conebot.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path: list[str] = []
html_title = f"conebot {release}"

myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_class_signature = "separated"
# Each object is documented once, in the module that defines it (re-exports in __all__ are not
# repeated; references to them are sent to the definition, see _resolve below).
# Fields are listed (undoc-members) so that a reference to one (:attr:`Plan.verification`)
# has a target; their descriptions are the class's "Attributes:" section.
autodoc_default_options = {
    "members": True,
    "undoc-members": True,
    "show-inheritance": True,
    "ignore-module-all": True,
}
autodoc_preserve_defaults = True
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" as a field list, not a second object description
napoleon_use_rtype = False

# Every reference to conebot must resolve (nitpicky, -n). Names from other libraries cannot be
# linked offline (no intersphinx: CI reaches no documentation sites), so only those are let go.
_EXTERNAL = (
    "numpy",
    "np",
    "numpy.typing",
    "npt",
    "NDArray",
    "ArrayLike",
    "DTypeLike",
    "scipy",
    "sympy",
    "matplotlib",
    "mpl_toolkits",
    "plotly",
    "ruckig",
    "tqdm",
    "argparse",
    "collections",
    "collections.abc",
    "typing",
    "types",
    "pathlib",
    "os",
    "io",
    "dataclasses",
    "enum",
    "contextlib",
    "datetime",
    "csv",
    "json",
    "tomllib",
    "threading",
    "concurrent",
    "PIL",
    "imageio_ffmpeg",
    "coal",
    "asyncio",
    "fastapi",
    "starlette",
    "uvicorn",
    "pydantic",
    "mujoco",
    "dask",
    "distributed",
    "rosbags",
    "yaml",
    "sqlite3",
    "http",
    "signal",
    "subprocess",
    "socket",
    "toppra",
    "numba",
    "hmac",
    "queue",
    "logging",
)
_BUILTINS = (
    "int",
    "float",
    "complex",
    "str",
    "bytes",
    "bool",
    "object",
    "None",
    "list",
    "dict",
    "tuple",
    "set",
    "frozenset",
    "type",
    "slice",
    "range",
    "Ellipsis",
    "BaseException",
    "Exception",
    "ValueError",
    "TypeError",
    "KeyError",
    "OSError",
    "RuntimeError",
    "NotImplemented",
    "Path",
    "Any",
    "Callable",
    "Iterable",
    "Iterator",
    "Sequence",
    "Mapping",
    "Generator",
    "Literal",
    "Self",
    "NoReturn",
    "Final",
    "ClassVar",
    "Protocol",
    "TypeAlias",
    "Optional",
    "Union",
    "IO",
    "TextIO",
    "BinaryIO",
    "Axes",
    "Figure",
    "Axes3D",
    "Generator",
)
nitpick_ignore_regex = [
    (r"py:.*", "(?:{})(?:\\..*)?".format("|".join(re.escape(n) for n in _EXTERNAL))),
    (r"py:.*", "(?:{})".format("|".join(_BUILTINS))),
    # private names in signatures: a TypeVar; FloatArray (NDArray[np.float64], see conebot)
    (r"py:.*", r"conebot(?:\.\w+)*\._\w+(?:\.\w+)*"),
    (r"py:class", r"FloatArray"),
    # the standard library has no inventory here (offline): its classes in annotations
    (r"py:class", r"struct\.Struct"),
    # the request models' field types: Annotated aliases of conebot.shop.models (data, no class)
    (r"py:class", r"(?:Text|Name|Flavor|Coordinate|TrackId|UnixTime)"),
    # a one-capital-letter name in a signature is a TypeVar (T, R), which autodoc cannot link
    (r"py:class", r"conebot(?:\.\w+)*\.[A-Z]"),
]


# -------------------------------------------------------------------------------------------
# the API pages, generated from the package tree


def _public(path: Path, src: Path) -> bool:
    """No part of the dotted name starts with ``_`` (``__init__`` aside)."""
    parts = path.relative_to(src).with_suffix("").parts
    return not any(part.startswith("_") for part in parts if part != "__init__")


def _dotted(path: Path, src: Path) -> str:
    parts = path.relative_to(src).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _section(dotted: str, underline: str) -> list[str]:
    return [f"``{dotted}``", underline * (len(dotted) + 4), "", f".. automodule:: {dotted}", ""]


def _top_page(package: Path, src: Path) -> str:
    lines = _section(_dotted(package / "__init__.py", src), "=")
    lines[-1:] = [
        "   :no-members:",
        "",
        "The curated API",
        "---------------",
        "",
        "``import conebot`` gives these names; each is documented where it is defined.",
        "Arrays are float64: ``ndarray[tuple[Any, ...], dtype[float64]]`` in a",
        "signature (and ``FloatArray`` where a signature names it) is",
        "``numpy.typing.NDArray[numpy.float64]``.",
        "",
    ]
    for name in conebot.__all__:
        obj = getattr(conebot, name)
        if isinstance(obj, type) or callable(obj):
            role = "class" if isinstance(obj, type) else "func"
            lines.append(f"- :{role}:`{name} <{obj.__module__}.{obj.__qualname__}>`")
        else:
            lines.append(f"- ``{name}``")
    lines.append("")
    for path in sorted(package.glob("*.py")):  # the top-level public modules (errors)
        if path.name != "__init__.py" and _public(path, src):
            lines += _section(_dotted(path, src), "-")
    return "\n".join(lines)


def _package_page(package: Path, src: Path) -> str:
    """The subpackage's docstring, then each public module in it (and below it), in tree order."""
    lines = _section(_dotted(package / "__init__.py", src), "=")
    for path in sorted(package.rglob("*.py")):
        if path != package / "__init__.py" and _public(path, src):  # __main__.py is private
            lines += _section(_dotted(path, src), "-")
    return "\n".join(lines)


def write_api_pages(package: Path = PACKAGE, out: Path = API) -> list[str]:
    """Write ``conebot.rst`` and one ``conebot.<room>.rst`` per public subpackage; their names.

    The list comes from the tree: every directory of ``package`` with an ``__init__.py`` whose
    name does not start with ``_`` is a subpackage and gets a page.
    """
    src = package.parent
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    pages = {package.name: _top_page(package, src)}
    for init in sorted(package.glob("*/__init__.py")):
        if _public(init, src):
            pages[_dotted(init, src)] = _package_page(init.parent, src)
    for name, text in pages.items():
        (out / f"{name}.rst").write_text(text, "utf-8")
    return list(pages)


# -------------------------------------------------------------------------------------------
# docstrings are written as plain text with Google sections: |Δq| is an absolute value, not a
# reStructuredText substitution; a constant's one-line docstring is prose, not "type: text".


def _escape_bars(line: str) -> str:
    """``|`` outside inline literals becomes ``\\|`` (a literal bar)."""
    parts = re.split(r"(``.*?``|`[^`]*`)", line)
    return "".join(p if i % 2 else p.replace("|", r"\|") for i, p in enumerate(parts))


def _plain_bars(app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    literal_indent: int | None = None  # inside a literal block (after "::") deeper than this
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None and line.strip() and indent <= literal_indent:
            literal_indent = None
        if literal_indent is None and not line.lstrip().startswith((">>>", "...")):
            lines[i] = _escape_bars(line)
        if literal_indent is None and line.rstrip().endswith("::"):
            literal_indent = indent


def _napoleon_skips_constants(app: Any) -> None:
    """Napoleon reads everything but module constants and attributes (prose, not a type)."""
    listeners = app.events.listeners["autodoc-process-docstring"]
    for k, listener in enumerate(listeners):
        if listener.handler is napoleon._process_docstring:

            def handler(app: Any, what: str, *args: Any) -> None:
                if what not in ("data", "attribute", "property"):
                    napoleon._process_docstring(app, what, *args)

            listeners[k] = listener._replace(handler=handler)


# -------------------------------------------------------------------------------------------
# cross-references resolve the way a reader means them: a re-exported name
# (:func:`conebot.plan_order`, :func:`conebot.paper.paper_results_chain`) to where the object is
# defined and documented; a short name (:func:`plan_order` inside conebot.planning) to the one
# conebot object of that name. Two candidates or none stay a warning (an error in CI).


def _canonical(target: str) -> str | None:
    parts = target.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if isinstance(module, str) and isinstance(qualname, str) and not inspect.ismodule(obj):
            canonical = f"{module}.{qualname}"
            return canonical if canonical != target else None
        return None
    return None


def _scopes(node: Any) -> list[str]:
    """Where a name is looked up, innermost first: its class, its module, then as written."""
    module, cls = node.get("py:module"), node.get("py:class")
    return [f"{module}.{cls}." if module and cls else "", f"{module}." if module else "", ""]


def _resolve(app: Any, env: Any, node: Any, contnode: Any) -> Any:
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "").lstrip(".~")
    domain = env.get_domain("py")

    def xref(name: str) -> Any:
        return domain.resolve_xref(
            env, node["refdoc"], app.builder, node["reftype"], name, node, contnode
        )

    for scope in _scopes(node):  # a re-export or an inherited member: where it is defined
        name = scope + target
        if scope or name.startswith("conebot."):
            canonical = _canonical(name)
            if canonical is not None:
                return xref(canonical)
    matches = [
        m
        for m in domain.find_obj(
            env, node.get("py:module"), node.get("py:class"), target, node.get("reftype"), 1
        )
        if m[0].startswith("conebot.")
    ]
    return xref(matches[0][0]) if len(matches) == 1 else None


def setup(app: Any) -> dict[str, Any]:
    """The API pages, plain-text bars, prose constants, and the reader's cross-references."""
    app.connect("builder-inited", lambda app: write_api_pages())
    app.connect("autodoc-process-docstring", _plain_bars, priority=100)
    app.connect("builder-inited", _napoleon_skips_constants)
    app.connect("missing-reference", _resolve)
    return {"parallel_read_safe": True}
