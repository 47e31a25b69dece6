"""read_toml (conebot.config.toml): a TOML file's table, or one ConfigError that names the
file and what is wrong with it, for every way reading it can fail."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conebot.config.toml import read_toml
from conebot.errors import ConfigError


def test_a_file_reads_as_its_tables(tmp_path: Path) -> None:
    p = tmp_path / "cell.toml"
    p.write_text('name = "x"\n[arm]\nlengths = [0.1, 0.2]\n', "utf-8")
    assert read_toml(p) == {"name": "x", "arm": {"lengths": [0.1, 0.2]}}
    assert read_toml(str(p)) == read_toml(p)


def _not_a_dir(tmp_path: Path) -> Path:
    (tmp_path / "plain").write_text("", "utf-8")
    return tmp_path / "plain" / "cell.toml"


def _bad_utf8(tmp_path: Path) -> Path:
    (tmp_path / "latin1.toml").write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    return tmp_path / "latin1.toml"


def _bad_toml(tmp_path: Path) -> Path:
    (tmp_path / "bad.toml").write_text("[arm\nx = 1\n", "utf-8")
    return tmp_path / "bad.toml"


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda d: d / "missing.toml", r"missing\.toml: file not found$"),
        (lambda d: d, r": is a directory, expected a TOML file$"),
        (_not_a_dir, r"plain/cell\.toml: cannot read \(Not a directory\)$"),
        (_bad_utf8, r"latin1\.toml: not valid UTF-8 text \(invalid continuation byte\)$"),
        (_bad_toml, r"bad\.toml: invalid TOML: .*line 1"),
    ],
)
def test_every_failure_is_one_config_error_naming_the_file(
    tmp_path: Path, make: object, match: str
) -> None:
    path = make(tmp_path)  # type: ignore[operator]
    with pytest.raises(ConfigError, match=match):
        read_toml(path)


def test_an_empty_path_is_refused() -> None:
    with pytest.raises(ConfigError, match="an empty path was given; expected a TOML file"):
        read_toml("")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root reads any file")
def test_an_unreadable_file_says_permission_denied(tmp_path: Path) -> None:
    p = tmp_path / "secret.toml"
    p.write_text("x = 1\n", "utf-8")
    p.chmod(0)
    try:
        with pytest.raises(ConfigError, match=r"secret\.toml: permission denied$"):
            read_toml(p)
    finally:
        p.chmod(0o600)
