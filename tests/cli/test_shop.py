"""``conebot shop`` on the command line: help with examples, usage errors (exit 2)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import run


def test_help_has_examples(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "shop", "--help")
    assert code == 0 and "examples:" in out and "conebot shop --cell compact" in out
    assert "--token-file" in out and "--speed" in out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("--port", "0"), "--port: '0' is outside 1..65535"),
        (("--speed", "nan"), "--speed: 'nan' is outside 0.01..1000"),
        (("--speed", "0"), "--speed: '0' is outside"),
        (("--cell", "nowhere.toml"), "--cell"),
        (("--db", "/does/not/exist/shop.sqlite"), "--db /does/not/exist/shop.sqlite: folder"),
        (("--token-file", "/does/not/exist"), "--token-file /does/not/exist: cannot read"),
    ],
)
def test_bad_flags_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], args: tuple[str, ...], match: str
) -> None:
    pytest.importorskip("fastapi")
    code, out, err = run(capsys, "shop", *args)
    assert code == 2 and out == "", err
    assert match in err and len(err.strip().splitlines()) == 1, err


def test_an_empty_token_file_is_refused(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    pytest.importorskip("fastapi")
    f = tmp_path / "token"
    f.write_text("  \n")
    code, _, err = run(capsys, "shop", "--token-file", str(f), "--db", str(tmp_path / "s.db"))
    assert code == 2 and "needs one token of 1 to 4096 bytes" in err


def test_a_db_that_is_not_sqlite_is_refused_and_left_as_it_was(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """It ended in a traceback (sqlite3.DatabaseError from PRAGMA journal_mode=WAL)."""
    pytest.importorskip("fastapi")
    notes = tmp_path / "notes.txt"
    raw = b"shopping list: cones, sprinkles\n\x00\xff"
    notes.write_bytes(raw)
    code, out, err = run(capsys, "shop", "--db", str(notes))
    assert code == 2 and out == "", err
    assert err.strip() == (
        f"conebot shop: error: --db: {notes}: not an SQLite database: "
        "starts with 'shopping list: c'"
    )
    assert notes.read_bytes() == raw  # byte for byte, and no -wal or -shm beside it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    code, _, err = run(capsys, "shop", "--db", str(tmp_path))
    assert code == 2 and err.strip().endswith(
        f"{tmp_path}: not an SQLite database: it is a directory"
    )
