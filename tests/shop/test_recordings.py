"""The shop records every order: a real ``conebot shop`` process serves orders through the
HTTP API; each order's MCAP file appears beside the database once its run ended, opens with
rosbags, holds the steps the shop logged for it, is served to the operator only, and beyond
``--keep-recordings`` the oldest are deleted."""

from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from conebot.config import load_cell
from conebot.errors import InputError
from conebot.planning import plan_order
from conebot.robot.recording import read_recording
from conebot.shop.recordings import Recordings
from tests.shop.conftest import ShopServer, op, wait_for

pytest.importorskip("mcap")
pytest.importorskip("rosbags")
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

CELL = load_cell("compact")


def test_paths_and_retention(tmp_path: Path) -> None:
    rec = Recordings.beside(tmp_path / "shop.sqlite", keep=2)
    assert rec.folder == tmp_path / "shop-recordings" and rec.ids() == []
    assert rec.path(7) == tmp_path / "shop-recordings" / "order-7.mcap"
    plan = plan_order(["mango"], CELL)
    for oid in (3, 10, 1, 2):
        run = rec.start(oid, CELL, plan, 100.0, driver="ideal")
        assert run.why == "" and run.hooks is not None
        run.hooks.rec.measured(0.0, np.zeros(4), np.zeros(4), None)
        assert rec.finish(run) == ""
    run = rec.start(11, CELL, plan, 100.0)
    assert run.hooks is not None and rec.finish(run) == ""  # a run that never read the arm:
    assert not rec.has(11)  # no file (the order is served again, and recorded then)
    assert rec.ids() == [3, 10]  # by order id, not by when written: the newest orders stay
    (rec.folder / "notes.txt").write_text("kept")  # not a recording: never touched
    assert rec.prune() == [] and (rec.folder / "notes.txt").exists()
    assert read_recording(rec.path(10)).info["order_id"] == 10
    off = Recordings(tmp_path / "off", keep=0)
    run = off.start(1, CELL, plan, 100.0)
    assert (run.hooks, run.why, run.on_read) == (None, "", None) and not off.folder.exists()
    with pytest.raises(InputError, match=r"keep = -1 is invalid; allowed: ≥ 0 recordings"):
        Recordings(tmp_path, keep=-1)


def test_a_folder_that_cannot_be_made_never_stops_an_order(tmp_path: Path) -> None:
    (tmp_path / "shop-recordings").write_text("a file where the folder would be")
    run = Recordings.beside(tmp_path / "shop.sqlite").start(
        1, CELL, plan_order(["mango"], CELL), 100.0
    )
    assert run.hooks is None and "cannot make" in run.why


def _until(pred, timeout: float = 60.0) -> None:  # type: ignore[no-untyped-def]
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return
        time.sleep(0.05)
    raise AssertionError("timed out")


def test_the_shop_records_each_order_and_keeps_the_newest(tmp_path: Path) -> None:
    db = tmp_path / "shop.sqlite"
    folder = tmp_path / "shop-recordings"
    srv = ShopServer(db, speed=50.0, extra=("--keep-recordings", "2")).start()
    try:
        c = httpx.Client(base_url=srv.url, timeout=10)
        flavors = [["vanilla"], ["mango", "chocolate"], ["chocolate"]]
        ids = [c.post("/api/orders", json={"flavors": f}).json()["id"] for f in flavors]
        for oid in ids:
            wait_for(c, oid, "ready")
        _until(
            lambda: (
                sorted(p.name for p in folder.iterdir())
                == [f"order-{ids[1]}.mcap", f"order-{ids[2]}.mcap"]
            )
        )
        last = ids[-1]
        assert c.get(f"/api/orders/{last}").json()["recording"] == f"/api/orders/{last}/recording"
        assert "recording" not in c.get(f"/api/orders/{ids[0]}").json()  # deleted
        assert c.get(f"/api/orders/{last}/recording").status_code == 401  # operator only
        got = c.get(f"/api/orders/{last}/recording", headers=op())
        assert got.status_code == 200
        assert got.content == (folder / f"order-{last}.mcap").read_bytes()
        gone = c.get(f"/api/orders/{ids[0]}/recording", headers=op())
        assert gone.status_code == 404 and "newest 2 kept" in gone.json()["error"]
    finally:
        srv.stop()
    with sqlite3.connect(db) as con:  # what the shop logged, read without conebot
        logged = [
            json.loads(d).get("step", "")
            for (d,) in con.execute(
                "SELECT detail FROM events WHERE order_id = ? AND kind = 'status' ORDER BY id",
                (last,),
            )
        ]
    steps = [s for s in logged if s and s != "planning"]
    path = folder / f"order-{last}.mcap"
    rec = read_recording(path)
    assert [e["step"] for e in rec.events if e["kind"] == "step"] == steps
    assert rec.info["order_id"] == last and rec.info["order"] == flavors[-1]
    assert rec.report()["outcome"] == "done" and rec.end()["cycles"] == rec.t.size
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        (js,) = [x for x in r.connections if x.topic == "/joint_states"]
        assert js.msgcount == rec.t.size
        stamps = [t for _, t, _ in r.messages([js])]
    assert np.all(np.diff(stamps) > 0)
    assert abs(stamps[0] / 1e9 - path.stat().st_mtime) < 120  # real time, this run's
