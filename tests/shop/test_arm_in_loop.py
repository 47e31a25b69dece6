"""The shop knows where the arm is: a real ``conebot shop`` process on the ideal driver (whose
position, like a real arm's, survives the process: ``DB.arm``), driven through the HTTP API.

After a stop, a cancel, an emergency stop or a SIGKILL the configuration the shop reports is
the driver's, the next motion is a verified recovery from exactly there, and a second shop on
the same database is refused."""

from __future__ import annotations

import struct
import subprocess
import sys
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from conebot.config import load_cell
from tests.shop.conftest import SRC, TOKEN, ShopServer, op, wait_for

CELL = load_cell("compact")
HOME = CELL.station("home").options


def _arm(c: httpx.Client) -> dict:  # type: ignore[type-arg]
    return c.get("/api/operator/state", headers=op()).json()["arm"]  # type: ignore[no-any-return]


def _events(c: httpx.Client, kind: str | None = None) -> list[dict]:  # type: ignore[type-arg]
    ev = c.get("/api/operator/state", params={"after": 0}, headers=op()).json()["events"]
    return [e for e in ev if kind is None or e["kind"] == kind]


def _kept(db: Path) -> np.ndarray:
    """Where the driver's arm is: its position file, read independently of conebot."""
    return np.array(struct.unpack("<4d", (db.parent / (db.name + ".arm")).read_bytes()[:32]))


def _home_distance(q: np.ndarray) -> float:
    return min(float(np.max(np.abs(q - h))) for h in HOME)


def _until(pred, timeout: float = 30.0) -> None:  # type: ignore[no-untyped-def]
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return
        time.sleep(0.1)  # an operator page polls a few times a second
    raise AssertionError("timed out")


def _at_step(c: httpx.Client, oid: int, step: str) -> None:
    _until(lambda: c.get(f"/api/orders/{oid}").json()["step"] == step)


@pytest.fixture
def shop(tmp_path: Path):  # type: ignore[no-untyped-def]
    srv = ShopServer(tmp_path / "shop.sqlite", speed=5.0).start()
    yield srv
    srv.stop()


def test_a_stop_brakes_and_reports_the_arm_where_it_is_then_recovers_from_there(
    shop: ShopServer,
) -> None:
    c = httpx.Client(base_url=shop.url, timeout=10)
    oid = c.post("/api/orders", json={"flavors": ["vanilla", "chocolate", "mango"]}).json()["id"]
    _at_step(c, oid, "flavor 2: chocolate")
    assert c.post("/api/operator/stop", headers=op()).json()["stopped"] == oid
    _until(lambda: _arm(c)["state"] == "stopped")
    arm = _arm(c)
    q = np.array(arm["q_rad"])
    assert _home_distance(q) > 0.1  # not home: where it stopped
    np.testing.assert_array_equal(q, _kept(shop.db))  # what the shop says is the driver's
    assert arm["q_cmd_rad"] == arm["q_rad"]  # the ideal arm is where it was told
    o = c.get(f"/api/orders/{oid}").json()
    assert o["status"] == "failed" and o["reason"] == "stopped by the operator"
    nxt = c.post("/api/orders", json={"flavors": ["mango"]}).json()["id"]
    time.sleep(0.5)
    assert c.get(f"/api/orders/{nxt}").json()["status"] == "queued"  # stopped: nothing moves
    np.testing.assert_array_equal(_kept(shop.db), q)
    c.post("/api/operator/resume", headers=op())
    wait_for(c, nxt, "ready", timeout=60)
    rec = [e for e in _events(c, "arm") if e.get("event") == "recovery"]
    assert len(rec) == 1 and rec[0]["goal"] == "home"
    np.testing.assert_array_equal(rec[0]["from_q_rad"], q)  # from exactly where it stood
    ends = [e for e in _events(c, "arm") if e.get("event") == "end"]
    assert [e["outcome"] for e in ends][:2] == ["stopped", "done"]  # the stop, the recovery
    # the braking: a stopping event, then the run ended stopped
    assert any(e.get("event") == "stopping" for e in _events(c, "arm"))
    assert "executor error" not in str(_events(c))  # no jump was ever refused by the driver


def test_a_cancel_mid_order_recovers_by_itself_from_where_the_arm_stopped(shop: ShopServer) -> None:
    c = httpx.Client(base_url=shop.url, timeout=10)
    oid = c.post("/api/orders", json={"flavors": ["vanilla", "mango"]}).json()["id"]
    nxt = c.post("/api/orders", json={"flavors": ["chocolate"]}).json()["id"]
    _at_step(c, oid, "flavor 1: vanilla")
    r = c.post(f"/api/orders/{oid}/cancel", headers=op())
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    wait_for(c, nxt, "ready", timeout=60)
    arm_ev = _events(c, "arm")
    stopped = next(e for e in arm_ev if e.get("event") == "end" and e["outcome"] == "stopped")
    rec = next(e for e in arm_ev if e.get("event") == "recovery")
    assert _home_distance(np.array(rec["from_q_rad"])) > 0.1
    ids = [e["id"] for e in arm_ev]
    assert ids.index(stopped["id"]) < ids.index(rec["id"])
    assert c.get(f"/api/orders/{oid}").json()["status"] == "cancelled"
    assert "executor error" not in str(_events(c))


def test_an_emergency_stop_holds_at_once_and_resume_recovers(shop: ShopServer) -> None:
    c = httpx.Client(base_url=shop.url, timeout=10)
    oid = c.post("/api/orders", json={"flavors": ["mango"]}).json()["id"]
    _at_step(c, oid, "flavor 1: mango")
    assert c.post("/api/operator/estop", headers=op()).json()["estopped"] == oid
    _until(lambda: _arm(c)["state"] == "estop")
    arm = _arm(c)
    np.testing.assert_array_equal(arm["q_rad"], _kept(shop.db))
    o = c.get(f"/api/orders/{oid}").json()
    assert o["status"] == "failed" and o["reason"] == "emergency stop"
    c.post("/api/operator/resume", headers=op())
    _until(lambda: _arm(c)["state"] == "idle" and _home_distance(_kept(shop.db)) < 1e-9)


def test_after_sigkill_the_restarted_shop_reads_the_arm_and_recovers_first(tmp_path: Path) -> None:
    db = tmp_path / "shop.sqlite"
    srv = ShopServer(db, speed=5.0).start()
    c = httpx.Client(base_url=srv.url, timeout=10)
    oid = c.post("/api/orders", json={"flavors": ["vanilla", "chocolate"]}).json()["id"]
    _at_step(c, oid, "flavor 1: vanilla")
    srv.kill()
    q = _kept(db)
    assert _home_distance(q) > 0.05  # the arm stayed where the process died
    srv.start()
    try:
        c = httpx.Client(base_url=srv.url, timeout=10)
        arm = _arm(c)  # before anything moved: the arm where it was left (or on its way home)
        assert arm["q_rad"] is not None
        seen = [e for e in _events(c, "arm") if e.get("event") == "not at home"]
        assert len(seen) == 1
        np.testing.assert_array_equal(seen[0]["q_rad"], q)
        nxt = c.post("/api/orders", json={"flavors": ["mango"]}).json()["id"]
        wait_for(c, nxt, "ready", timeout=60)
        rec = [e for e in _events(c, "arm") if e.get("event") == "recovery"]
        np.testing.assert_array_equal(rec[0]["from_q_rad"], q)
        assert c.get(f"/api/orders/{oid}").json()["status"] == "interrupted"
    finally:
        srv.stop()


def test_a_second_shop_on_the_same_database_is_refused_and_changes_nothing(
    shop: ShopServer,
) -> None:
    c = httpx.Client(base_url=shop.url, timeout=10)
    oid = c.post("/api/orders", json={"flavors": ["vanilla", "chocolate", "mango"]}).json()["id"]
    wait_for(c, oid, "preparing")
    import os

    env = {**os.environ, "CONEBOT_SHOP_TOKEN": TOKEN, "PYTHONPATH": str(SRC)}
    second = subprocess.run(
        [
            sys.executable,
            "-m",
            "conebot.cli",
            "shop",
            "--cell",
            "compact",
            "--db",
            str(shop.db),
            "--port",
            "1",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert second.returncode == 2, second.stderr
    assert shop.proc is not None
    assert f"database {shop.db} is held by process {shop.proc.pid}" in second.stderr
    assert len(second.stderr.strip().splitlines()) == 1  # one line, no traceback
    o = c.get(f"/api/orders/{oid}").json()
    assert o["status"] in ("preparing", "ready")  # not marked interrupted by the second


def test_the_shop_serves_on_the_mujoco_twin_and_recovers_it_after_a_stop(tmp_path: Path) -> None:
    pytest.importorskip("mujoco")
    from conebot.planning import plan_order

    plan = plan_order(["vanilla", "mango"], CELL)  # the order's plan, as the shop makes it
    qd = plan.evaluate(np.linspace(0.0, plan.cycle_time_s, 4000))[1]
    cycle = np.max(np.abs(qd), axis=0) * 5.0 / CELL.driver.rate_hz  # one --speed 5 cycle
    srv = ShopServer(tmp_path / "shop.sqlite", speed=5.0, extra=("--driver", "mujoco")).start()
    try:
        c = httpx.Client(base_url=srv.url, timeout=10)
        oid = c.post("/api/orders", json={"flavors": ["vanilla", "mango"]}).json()["id"]
        _at_step(
            c,
            oid,
            "flavor 2: mango",
        )
        arm = _arm(c)
        assert arm["driver"] == "mujoco"
        # measured and commanded differ by the servo's error (the twin tracks within 0.07°,
        # docs/benchmarks.md) and the cycle between the reading and the set point it answers
        # (the set point is where the arm is to be at the cycle's end: at --speed 5 a cycle
        # moves the command 5 periods of the plan), and only by that
        err = np.abs(np.array(arm["q_rad"]) - np.array(arm["q_cmd_rad"]))
        assert np.all(err <= cycle + np.radians(0.1)), (err, cycle)
        c.post("/api/operator/stop", headers=op())
        _until(lambda: _arm(c)["state"] == "stopped")
        stopped = np.array(_arm(c)["q_rad"])
        nxt = c.post("/api/orders", json={"flavors": ["chocolate"]}).json()["id"]
        c.post("/api/operator/resume", headers=op())
        wait_for(c, nxt, "ready", timeout=90)
        rec = next(e for e in _events(c, "arm") if e.get("event") == "recovery")
        # the recovery starts from the arm as read when it was planned (the held twin barely
        # moves between the stop and the resume)
        assert np.max(np.abs(np.array(rec["from_q_rad"]) - stopped)) < np.radians(0.5)
        assert "executor error" not in str(_events(c))
    finally:
        srv.stop()


def test_the_shop_drives_a_dynamixel_bus_and_a_second_shop_on_its_port_is_refused(
    tmp_path: Path,
) -> None:
    """The real SDK in a real shop process, against the Protocol 2.0 emulator on a pty; the
    arm stands 10° of joint 1 off home at power-on, so the shop recovers before serving."""
    pytest.importorskip("dynamixel_sdk")
    pytest.importorskip("termios")
    import math
    import os

    from tests.robot.dxl_emulator import Bus

    ids = list(CELL.driver.ids)
    q0 = CELL.station("home").q + np.array([math.radians(10), 0, 0, 0])
    ticks = [round(2048 + x * 4096 / (2 * math.pi)) for x in q0]
    with Bus(
        ids, {1: 1120, 2: 1120, 3: 1120, 4: 1020}, positions=dict(zip(ids, ticks, strict=True))
    ) as bus:
        srv = ShopServer(
            tmp_path / "shop.sqlite",
            speed=1.0,
            extra=("--driver", "dynamixel", "--serial-port", bus.port),
        ).start()
        try:
            c = httpx.Client(base_url=srv.url, timeout=10)
            seen = [e for e in _events(c, "arm") if e.get("event") == "not at home"]
            assert len(seen) == 1
            np.testing.assert_allclose(seen[0]["q_rad"], q0, atol=math.pi / 4096)
            env = {**os.environ, "CONEBOT_SHOP_TOKEN": TOKEN, "PYTHONPATH": str(SRC)}
            second = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "conebot.cli",
                    "shop",
                    "--cell",
                    "compact",
                    "--db",
                    str(tmp_path / "other.sqlite"),
                    "--port",
                    "1",
                    "--driver",
                    "dynamixel",
                    "--serial-port",
                    bus.port,
                ],
                env=env,
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert second.returncode == 2
            assert srv.proc is not None
            assert f"serial port {bus.port} is held by process {srv.proc.pid}" in second.stderr
            oid = c.post("/api/orders", json={"flavors": ["mango"]}).json()["id"]
            wait_for(c, oid, "ready", timeout=90)
            home = [round(2048 + x * 4096 / (2 * math.pi)) for x in CELL.station("home").q]
            _until(lambda: _arm(c)["state"] == "idle", timeout=30)
            time.sleep(0.5)
            assert [round(s.position) for s in bus.servos.values()] == home
        finally:
            srv.stop()
