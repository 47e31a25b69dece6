"""Atomic output: a file appears whole or not at all."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from conebot._files import atomic_path
from conebot.errors import InputError


def test_the_file_appears_only_when_the_writer_finished(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_text("old")
    with atomic_path(target) as tmp:
        tmp.write_text("new, whole")
        assert target.read_text() == "old"  # a reader still sees the old file
        assert tmp.parent == target.parent and tmp.suffix == ".csv"
    assert target.read_text() == "new, whole"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]
    mode = target.stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask  # the permissions an ordinary open() gives


def test_a_failed_writer_leaves_the_old_file_and_no_temporary(tmp_path: Path) -> None:
    target = tmp_path / "out.csv"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("writer died")
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]


def test_an_unwritable_folder_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot write"), atomic_path(tmp_path / "no" / "x.csv"):
        pass
