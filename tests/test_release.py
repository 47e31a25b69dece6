"""A release rests on: one version everywhere, the license, ``python -m conebot``, the wheel check.

The wheel itself is built, checked and installed by ``.ci/run``'s release step; here the checker
it uses (``.ci/check_dist.py``) is shown to catch a missing data file and a stale module.
"""

from __future__ import annotations

import importlib.util
import io
import os
import re
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path
from types import ModuleType

import pytest

import conebot
from conebot.cli import main

ROOT = Path(__file__).parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text("utf-8"))


def _check_dist() -> ModuleType:
    spec = importlib.util.spec_from_file_location("check_dist", ROOT / ".ci" / "check_dist.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run_module(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    path = os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    return subprocess.run(
        [sys.executable, "-m", "conebot", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_the_version_is_written_once_and_everything_agrees() -> None:
    assert PYPROJECT["project"]["dynamic"] == ["version"]
    assert "version" not in PYPROJECT["project"]
    attr = PYPROJECT["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    assert attr == "conebot._version.__version__"
    assert re.fullmatch(r"\d+\.\d+\.\d+", conebot.__version__)
    cff = (ROOT / "CITATION.cff").read_text("utf-8")
    cff_version = re.search(r"^version: (\S+)$", cff, re.M)
    assert cff_version is not None and cff_version[1] == conebot.__version__
    changelog = (ROOT / "CHANGELOG.md").read_text("utf-8")
    assert "## [Unreleased]" in changelog
    assert re.search(
        rf"^## \[{re.escape(conebot.__version__)}\] - \d{{4}}-\d\d-\d\d$", changelog, re.M
    )


def test_the_license_file_is_the_mit_text_that_pyproject_names() -> None:
    assert PYPROJECT["project"]["license"] == "MIT"
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]
    text = (ROOT / "LICENSE").read_text("utf-8")
    assert text.startswith("MIT License\n\nCopyright (c) ")
    assert "Permission is hereby granted, free of charge" in text
    assert 'THE SOFTWARE IS PROVIDED "AS IS", WITHOUT WARRANTY OF ANY KIND' in text
    assert "license: MIT" in (ROOT / "CITATION.cff").read_text("utf-8")


def test_version_flag(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"conebot {conebot.__version__}\n"


def test_python_dash_m_conebot_is_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    res = _run_module("order", "vanilla", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert main(["order", "vanilla"]) == 0
    assert res.stdout == capsys.readouterr().out
    assert "verifier" in res.stdout and "PASS" in res.stdout
    bad = _run_module("order", "pistachio", cwd=tmp_path)
    assert bad.returncode == 2 and "pistachio" in bad.stderr and "Traceback" not in bad.stderr
    version = _run_module("--version", cwd=tmp_path)
    assert (version.returncode, version.stdout) == (0, f"conebot {conebot.__version__}\n")


def _fake_dist(tmp_path: Path, files: set[str], version: str) -> tuple[Path, Path]:
    wheel = tmp_path / f"conebot-{version}-py3-none-any.whl"
    with zipfile.ZipFile(wheel, "w") as zf:
        for name in sorted(files):
            zf.writestr(name, "x")
        zf.writestr(f"conebot-{version}.dist-info/licenses/LICENSE", "MIT")
    sdist = tmp_path / f"conebot-{version}.tar.gz"
    with tarfile.open(sdist, "w:gz") as tf:
        for name in [
            *(f"src/{n}" for n in sorted(files)),
            "LICENSE",
            "README.md",
            "pyproject.toml",
        ]:
            info = tarfile.TarInfo(f"conebot-{version}/{name}")
            info.size = 1
            tf.addfile(info, io.BytesIO(b"x"))
    return wheel, sdist


def test_the_wheel_check_derives_the_files_from_the_source_tree() -> None:
    cd = _check_dist()
    shipped = cd.source_files()
    assert {
        "conebot/py.typed",
        "conebot/data/default.toml",
        "conebot/data/compact.toml",
        "conebot/__main__.py",
        "conebot/_version.py",
    } <= shipped
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in shipped)
    assert shipped == {
        p.relative_to(ROOT / "src").as_posix()
        for p in (ROOT / "src" / "conebot").rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    }
    assert cd.source_version() == conebot.__version__


def test_the_wheel_check_catches_a_missing_data_file_and_a_stale_module(tmp_path: Path) -> None:
    cd = _check_dist()
    shipped = cd.source_files()
    version = cd.source_version()
    wheel, sdist = _fake_dist(tmp_path, shipped, version)
    assert cd.check_wheel(wheel, shipped, version) == []
    assert cd.check_sdist(sdist, shipped, version) == []

    lacking = tmp_path / "lacking"
    lacking.mkdir()
    wheel, sdist = _fake_dist(
        lacking, (shipped - {"conebot/data/compact.toml"}) | {"conebot/old_module.py"}, version
    )
    assert cd.check_wheel(wheel, shipped, version) == [
        "wheel lacks conebot/data/compact.toml",
        "wheel has conebot/old_module.py, which is not in src/ (a stale build/?)",
    ]
    assert cd.check_sdist(sdist, shipped, version) == ["sdist lacks src/conebot/data/compact.toml"]
    assert cd.check_wheel(wheel, shipped, "9.9.9")[-2:] == [
        f"wheel {wheel.name} is not version 9.9.9",
        "wheel has no conebot-9.9.9.dist-info/licenses/LICENSE",
    ]
