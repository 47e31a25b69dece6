"""Check the built sdist and wheel against the source tree: every file ships, nothing else does.

Usage:  python .ci/check_dist.py DIST_DIR

The list of files to ship is derived from ``src/conebot`` itself (every file but caches), so a
new module, cell file or marker is checked without being named here. The wheel must hold
exactly those files under ``conebot/`` (a stale module left in ``build/`` fails as surely as a
missing data file) plus its ``.dist-info`` with the license; the sdist must hold them under
``src/`` with the license, the README and ``pyproject.toml``. Prints the wheel's contents and
size; exits 1 naming each problem.
"""

from __future__ import annotations

import ast
import sys
import tarfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PACKAGE = "conebot"
SDIST_MUST_HAVE = ("LICENSE", "README.md", "pyproject.toml")


def source_files(src: Path = SRC) -> set[str]:
    """Every file of the package in the source tree, as ``conebot/...`` (caches left out)."""
    files = (p for p in (src / PACKAGE).rglob("*") if p.is_file())
    return {
        p.relative_to(src).as_posix()
        for p in files
        if "__pycache__" not in p.parts and p.suffix not in (".pyc", ".pyo")
    }


def source_version(src: Path = SRC) -> str:
    """``__version__`` from ``_version.py``, read without importing the package."""
    tree = ast.parse((src / PACKAGE / "_version.py").read_text("utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__version__" for t in node.targets
        ):
            return str(ast.literal_eval(node.value))
    raise SystemExit("check_dist: no __version__ in _version.py")


def check_wheel(wheel: Path, shipped: set[str], version: str) -> list[str]:
    """Problems of one wheel: files missing or extra, no license, the wrong version."""
    with zipfile.ZipFile(wheel) as zf:
        names = {n for n in zf.namelist() if not n.endswith("/")}
    info = f"{PACKAGE}-{version}.dist-info/"
    inside = {n for n in names if not n.startswith(info)}
    problems = [f"wheel lacks {n}" for n in sorted(shipped - inside)]
    problems += [
        f"wheel has {n}, which is not in src/ (a stale build/?)" for n in sorted(inside - shipped)
    ]
    if not wheel.name.startswith(f"{PACKAGE}-{version}-"):
        problems.append(f"wheel {wheel.name} is not version {version}")
    if not any(n.startswith(info) and n.endswith("/LICENSE") for n in names):
        problems.append(f"wheel has no {info}licenses/LICENSE")
    return problems


def check_sdist(sdist: Path, shipped: set[str], version: str) -> list[str]:
    """Problems of one sdist: package files, the license, README or pyproject missing."""
    top = f"{PACKAGE}-{version}/"
    with tarfile.open(sdist) as tf:
        names = {m.name for m in tf.getmembers() if m.isfile()}
    if not all(n.startswith(top) for n in names):
        return [f"sdist {sdist.name} is not all under {top} (wrong version?)"]
    rel = {n[len(top) :] for n in names}
    problems = [f"sdist lacks src/{n}" for n in sorted(shipped) if f"src/{n}" not in rel]
    problems += [f"sdist lacks {n}" for n in SDIST_MUST_HAVE if n not in rel]
    return problems


def main(argv: list[str]) -> int:
    """Check ``DIST_DIR``'s one wheel and one sdist; print the wheel's contents; 0 or 1."""
    if len(argv) != 1:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    dist = Path(argv[0])
    wheels, sdists = sorted(dist.glob("*.whl")), sorted(dist.glob("*.tar.gz"))
    if len(wheels) != 1 or len(sdists) != 1:
        print(
            f"check_dist: want one wheel and one sdist in {dist}, found "
            f"{[p.name for p in wheels + sdists]}",
            file=sys.stderr,
        )
        return 1
    shipped, version = source_files(), source_version()
    problems = check_wheel(wheels[0], shipped, version) + check_sdist(sdists[0], shipped, version)
    with zipfile.ZipFile(wheels[0]) as zf:
        infos = sorted(zf.infolist(), key=lambda i: i.filename)
    print(
        f"{wheels[0].name}: {wheels[0].stat().st_size / 1024:.1f} KiB, {len(infos)} files "
        f"({sum(i.file_size for i in infos) / 1024:.1f} KiB unpacked)"
    )
    for i in infos:
        print(f"  {i.file_size:9d}  {i.filename}")
    print(f"{sdists[0].name}: {sdists[0].stat().st_size / 1024:.1f} KiB")
    for p in problems:
        print(f"check_dist: {p}", file=sys.stderr)
    if not problems:
        print(f"check_dist: the wheel holds all {len(shipped)} files of src/{PACKAGE} and no other")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
