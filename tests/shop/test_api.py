"""The shop's JSON API against a real uvicorn process and a real SQLite file."""

from __future__ import annotations

import itertools
import json
import sqlite3
import threading
import time
from pathlib import Path

import httpx
import pytest

from conebot.config import load_cell
from conebot.planning import plan_order
from tests.shop.conftest import TOKEN, ShopServer, op, wait_for

TINY = str(Path(__file__).parent / "data" / "tiny.toml")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    srv = ShopServer(tmp_path_factory.mktemp("api") / "shop.sqlite", speed=50, cell=TINY)
    srv.start()
    yield srv
    srv.stop()


def _stream(url: str, out: list[dict], done: threading.Event) -> None:  # type: ignore[type-arg]
    with httpx.stream("GET", url, timeout=60) as r:
        event = ""
        for line in r.iter_lines():
            if line.startswith("event: "):
                event = line[7:]
            elif line.startswith("data: ") and event == "status":
                out.append({"t": time.monotonic(), **json.loads(line[6:])})
                if out[-1]["status"] in ("collected", "cancelled", "failed", "interrupted"):
                    break
    done.set()


def test_order_stream_execute_collect(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    # paused until the stream is open, so that it sees the order from its first state
    assert c.post("/api/operator/pause", headers=op()).status_code == 200
    r = c.post(
        "/api/orders",
        json={"flavors": ["vanilla", "Mango"], "name": "Ada"},
        headers={"Idempotency-Key": "e2e-1"},
    )
    assert r.status_code == 201, r.text
    o = r.json()
    assert o["flavors"] == ["vanilla", "mango"] and o["status"] in ("queued", "preparing")
    assert o["estimated_ready_s"] > 0 and o["position"] >= 0
    # committed before the 201: the file on disk has it
    with sqlite3.connect(server.db) as db:
        assert db.execute("SELECT flavors FROM orders WHERE id = ?", (o["id"],)).fetchone() == (
            '["vanilla", "mango"]',
        )
    seen: list[dict] = []  # type: ignore[type-arg]
    done = threading.Event()
    threading.Thread(
        target=_stream, args=(f"{server.url}/api/orders/{o['id']}/events", seen, done), daemon=True
    ).start()
    t0 = time.monotonic()
    while not seen and time.monotonic() - t0 < 20:  # the stream's first event: its state now
        time.sleep(0.01)
    assert seen and seen[0]["status"] == "queued", seen
    assert c.post("/api/operator/resume", headers=op()).status_code == 200
    ready = wait_for(c, o["id"], "ready")
    planned = plan_order(["vanilla", "mango"], load_cell(TINY)).cycle_time_s
    assert ready["cycle_s"] == pytest.approx(planned, rel=1e-12)  # the library's plan, run
    r = c.post(f"/api/orders/{o['id']}/collected", headers=op())
    assert r.status_code == 200 and r.json()["status"] == "collected"
    assert done.wait(20)
    statuses = [s["status"] for s in seen]
    steps = [s["step"] for s in seen if s["status"] == "preparing"]
    assert statuses[0] == "queued" and statuses[-2:] == ["ready", "collected"]
    assert "preparing" in statuses
    # the stream sends the order's state when it changes (coalescing: at speed 50 a step can
    # be over before the stream looks), so what it shows comes in the order the cone is made
    order = ["planning", "cone", "flavor 1: vanilla", "flavor 2: mango", "handing over"]
    assert steps and [order.index(s) for s in steps] == sorted(order.index(s) for s in steps)
    # every step is in the database's event log with its time
    ev = c.get("/api/operator/state", headers=op()).json()["events"]
    mine = [e for e in ev if e["order_id"] == o["id"]]
    assert [
        e.get("step") for e in mine if e["kind"] == "status" and e["status"] == "preparing"
    ] == order
    assert all(b["t"] >= a["t"] for a, b in itertools.pairwise(mine))


def test_the_wait_for_a_new_order(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    w = c.get("/api/wait", params={"flavors": ["vanilla", "mango"]}).json()
    assert w["flavors"] == ["vanilla", "mango"] and w["estimated_ready_s"] > 0
    r = c.get("/api/wait", params={"flavors": ["vanilla"] * 4})
    assert r.status_code == 422 and r.json()["field"] == "flavors"


def test_the_wait_says_what_the_people_sensor_costs(tmp_path: Path) -> None:
    """Issue 27: on a cell whose tracker sees 1.55 m (the tiny cell's vanilla mango needs
    1.93 m) the estimate carries the time the range adds, as the library plans it; null until
    the order is planned."""
    import dataclasses

    text = Path(TINY).read_text().replace("[ssm]\n", "[ssm]\nsensing_range_m = 1.55\n", 1)
    cell_path = tmp_path / "short_range.toml"
    cell_path.write_text(text)
    cell = load_cell(str(cell_path))
    expected = plan_order(["vanilla", "mango"], cell).sensing_slowdown_s
    free = dataclasses.replace(cell, ssm=dataclasses.replace(cell.ssm, sensing_range_m=1e3))
    assert expected > 0.1 and plan_order(["vanilla", "mango"], free).sensing_slowdown_s == 0
    srv = ShopServer(tmp_path / "shop.sqlite", speed=50, cell=str(cell_path)).start()
    try:
        c = httpx.Client(base_url=srv.url, timeout=10)
        flavors = {"flavors": ["vanilla", "mango"]}
        first = c.get("/api/wait", params=flavors).json()["sensing_cost_s"]
        assert first is None or first == pytest.approx(expected, abs=1e-9)  # planning races it
        wait_for(c, c.post("/api/orders", json=flavors).json()["id"], "ready")
        w = c.get("/api/wait", params=flavors).json()
        assert w["sensing_cost_s"] == pytest.approx(expected, abs=1e-9)
    finally:
        srv.stop()


def test_idempotency_replay_and_conflict(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    body = {"flavors": ["chocolate"]}
    a = c.post("/api/orders", json=body, headers={"Idempotency-Key": "idem-7"})
    b = c.post("/api/orders", json=body, headers={"Idempotency-Key": "idem-7"})
    assert a.status_code == b.status_code == 201
    assert a.json()["id"] == b.json()["id"] and b.headers["Idempotent-Replayed"] == "true"
    r = c.post("/api/orders", json={"flavors": ["mango"]}, headers={"Idempotency-Key": "idem-7"})
    assert r.status_code == 409 and r.json()["field"] == "Idempotency-Key"
    with sqlite3.connect(server.db) as db:
        n = db.execute("SELECT COUNT(*) FROM orders WHERE idem_key = 'idem-7'").fetchone()
    assert n == (1,)


@pytest.mark.parametrize(
    ("body", "field", "value"),
    [
        ({"flavors": ["pistachio"]}, "flavors[0]", "pistachio"),
        ({"flavors": ["vanilla"] * 4}, "flavors", ["vanilla"] * 4),
        ({"flavors": []}, "flavors", []),
        ({}, "flavors", None),
        ({"flavors": ["vanilla"], "size": "xl"}, "size", "xl"),
        ({"flavors": ["vanilla"], "name": "x" * 41}, "name", "x" * 41),
        ({"flavors": ["vanilla"], "name": "a\u0000b"}, "name", "a\u0000b"),
        ({"flavors": [3]}, "flavors[0]", 3),
    ],
)
def test_bad_orders_are_refused_naming_field_value_allowed(
    server: ShopServer,
    body: dict,  # type: ignore[type-arg]
    field: str,
    value: object,
) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    before = c.get("/api/operator/stats", headers=op()).json()["orders"]
    r = c.post("/api/orders", json=body)
    assert r.status_code == 422, r.text
    e = r.json()
    assert e["field"] == field and e["value"] == value and e["allowed"]
    assert field in e["error"] and "allowed" in e["error"]
    assert c.get("/api/operator/stats", headers=op()).json()["orders"] == before


def test_malformed_json_nan_and_oversize(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    r = c.post("/api/orders", content=b'{"flavors": [NaN]}')  # NaN is not JSON (RFC 8259)
    assert r.status_code == 400 and r.json()["value"] == '{"flavors": [NaN]}'
    assert "NaN" in r.json()["error"] and r.json()["field"] == "body"
    for body in (b'{"flavors": ', b"", b"\xff\xfe", b"[" * 65 + b"]" * 65, b"1" * 5000):
        r = c.post("/api/orders", content=body)
        assert r.status_code == 400 and r.json()["field"] == "body", (body[:20], r.text)
    r = c.post("/api/orders", content=b'{"flavors": ["vanilla"], "name": "\\ud800"}')
    assert r.status_code == 422 and r.json()["field"] == "name"  # JSON, but not valid text
    r = c.post(
        "/api/orders", content=b'{"flavors": ["vanilla"]}', headers={"Content-Type": "text/plain"}
    )  # read as JSON whatever the type
    assert r.status_code == 201
    big = json.dumps({"flavors": ["vanilla"], "name": "x" * 20_000}).encode()
    r = c.post("/api/orders", content=big, headers={"Content-Type": "application/json"})
    assert r.status_code == 413 and "16384" in r.json()["allowed"]

    def chunks():  # type: ignore[no-untyped-def]
        yield b'{"flavors": ["vanilla"], "name": "'
        for _ in range(40):
            yield b"y" * 1000
        yield b'"}'

    r = c.post("/api/orders", content=chunks())  # no Content-Length: counted as it streams
    assert r.status_code == 413
    r = c.post("/api/people", content=b"[" + b"1," * 10_000 + b"1]")
    assert r.status_code == 413


def test_operator_endpoints_need_the_token(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    o = c.post("/api/orders", json={"flavors": ["vanilla"]}).json()
    before = c.get("/api/operator/state", headers=op()).json()
    endpoints = [
        ("POST", "/api/operator/pause"),
        ("POST", "/api/operator/resume"),
        ("POST", "/api/operator/stop"),
        ("POST", f"/api/orders/{o['id']}/cancel"),
        ("POST", f"/api/orders/{o['id']}/collected"),
        ("GET", "/api/operator/stats"),
        ("GET", "/api/operator/state"),
        ("GET", "/api/operator/stream"),
        ("GET", f"/api/orders/{o['id']}/recording"),
    ]
    bad = [
        {},
        {"Authorization": "Bearer wrong"},
        {"Authorization": f"Basic {TOKEN}"},
        {"Authorization": f"Bearer {TOKEN}x"},
        {"Authorization": TOKEN},
    ]
    for method, path in endpoints:
        for h in bad:
            r = c.request(method, path, headers=h)
            assert r.status_code == 401, (method, path, h, r.status_code)
            assert r.headers["WWW-Authenticate"] == "Bearer"
    after = c.get("/api/operator/state", headers=op()).json()
    assert after["arm"]["paused"] is before["arm"]["paused"] is False
    assert c.get(f"/api/orders/{o['id']}").json()["status"] != "cancelled"
    ops = [e for e in after["events"] if e["kind"] == "operator"]
    assert ops == [e for e in before["events"] if e["kind"] == "operator"]


def test_sql_in_any_field_is_stored_as_text(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    evil = "x'); DROP TABLE orders; --"
    r = c.post(
        "/api/orders",
        json={"flavors": ["vanilla"], "name": evil},
        headers={"Idempotency-Key": "k' OR '1'='1"},
    )
    assert r.status_code == 201
    oid = r.json()["id"]
    assert c.get(f"/api/orders/{oid}").json()["name"] == evil
    r = c.post("/api/orders", json={"flavors": ["vanilla'; DELETE FROM orders; --"]})
    assert r.status_code == 422
    with sqlite3.connect(server.db) as db:
        assert db.execute("SELECT name, idem_key FROM orders WHERE id = ?", (oid,)).fetchone() == (
            evil,
            "k' OR '1'='1",
        )
        assert db.execute("SELECT COUNT(*) FROM orders").fetchone()[0] >= oid
    assert c.get("/api/orders/999999").status_code == 404


def test_people_frames_are_validated(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)

    def good(**kw: object) -> dict:  # type: ignore[type-arg]
        return {
            "id": "p1",
            "position": [2.0, 0.0, 1.0],
            "radius": 0.2,
            "timestamp": time.time(),
            **kw,
        }

    assert c.post("/api/people", json={"people": [good()]}).status_code == 200
    cases = [
        (lambda: {"people": [good(position=[1.0, 2.0])]}, "people[0].position"),
        (lambda: {"people": [good(radius=-1)]}, "people[0].radius"),
        (lambda: {"people": [good(timestamp=time.time() - 60)]}, "people[0].timestamp"),
        (lambda: {"people": [good(timestamp=time.time() + 60)]}, "people[0].timestamp"),
        (lambda: {"people": []}, "timestamp"),
        (lambda: {"people": [good(), good()]}, "people[1].id"),
        (lambda: {"people": [good(id="")]}, "people[0].id"),
        (lambda: {"people": "nobody"}, "people"),
    ]
    for body, field in cases:
        r = c.post("/api/people", json=body())
        assert r.status_code == 422 and r.json()["field"] == field, (field, r.text)
    r = c.post(
        "/api/people",
        content=b'{"people": [{"id": "p", "position": [NaN, 0, 0], '
        b'"radius": 0.2, "timestamp": 1}]}',
    )
    assert r.status_code == 400 and r.json()["field"] == "body"  # NaN is not JSON
    # an empty frame with a fresh timestamp clears the cell
    assert c.post("/api/people", json={"people": [], "timestamp": time.time()}).status_code == 200


def test_pages_and_docs_are_offline(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    for path in ("/", "/operator", "/docs"):
        r = c.get(path)
        assert r.status_code == 200 and "default-src 'self'" in r.headers["content-security-policy"]
        assert "http://" not in r.text and "https://" not in r.text  # no CDN, nothing remote
    spec = c.get("/openapi.json").json()
    assert spec["info"]["version"] == "1" and "/api/orders" in spec["paths"]
    for name in ("kiosk.js", "kiosklive.js", "operator.js", "common.js", "shop.css"):
        text = c.get(f"/static/{name}").text
        assert "innerHTML" not in text and "https://" not in text  # user text is never markup
