"""The README's Python example runs as written (from the repository root)."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_readme_python_example_runs() -> None:
    text = (ROOT / "README.md").read_text("utf-8")
    start = text.index("```python\n") + len("```python\n")
    code = text[start : text.index("```", start)]
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        namespace: dict[str, object] = {}
        exec(compile(code, "README.md", "exec"), namespace)
    finally:
        os.chdir(cwd)
    assert namespace["report"].ok  # type: ignore[attr-defined]
