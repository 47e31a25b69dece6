"""Crash safety: SIGKILL at random moments; nothing acknowledged is lost or duplicated."""

from __future__ import annotations

from pathlib import Path

from tests.shop.crashing import check, run_cycles

CYCLES = 20


def test_sigkill_at_random_moments_loses_and_duplicates_nothing(tmp_path: Path) -> None:
    db = tmp_path / "shop.sqlite"
    log = run_cycles(db, CYCLES, seed=14)
    counts = check(db, log)
    assert log.cycles == CYCLES
    assert len(log.acked) >= CYCLES  # most posts got through before their kill
    assert counts.get("interrupted", 0) >= 1  # some kills hit an order being prepared
    assert counts.get("ready", 0) >= 1  # and the queue went on after them
