"""Requests crafted to break the API (each gave HTTP 500 before the models), the OpenAPI
document's schemas, the offline Swagger UI, and the one error shape; one real server."""

from __future__ import annotations

import hashlib
import re
from importlib import resources
from pathlib import Path

import httpx
import pytest

from tests.shop.conftest import ShopServer, op
from tests.shop.crashing import TINY

ERROR_KEYS = {"error", "field", "value", "allowed"}
VENDORED = Path(__file__).parents[2] / "src" / "conebot" / "shop" / "apidocs"


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    srv = ShopServer(tmp_path_factory.mktemp("crafted") / "shop.sqlite", speed=50, cell=TINY)
    srv.start()
    yield srv
    srv.stop()


def _connection(r: httpx.Response) -> object:
    """The client's end of the TCP connection that carried ``r``."""
    return r.extensions["network_stream"].get_extra_info("client_addr")


CRAFTED = [
    # refused, then writing the refusal raised UnicodeEncodeError (a lone surrogate)
    ("POST", "/api/orders", b'{"flavors": ["vanilla"], "name": "\\ud800"}', 422, "name", "\\ud800"),
    # OverflowError from SQLite (its INTEGER is 64-bit)
    ("GET", "/api/orders/9223372036854775808", None, 422, "order_id", "9223372036854775808"),
    (
        "GET",
        "/api/operator/state?after=99999999999999999999999",
        None,
        422,
        "after",
        "99999999999999999999999",
    ),
    # their neighbours
    ("GET", "/api/orders/9223372036854775807", None, 404, "order_id", 9223372036854775807),
    ("GET", "/api/orders/-9223372036854775809", None, 422, "order_id", "-9223372036854775809"),
    ("GET", "/api/orders/0", None, 422, "order_id", "0"),
    ("GET", "/api/operator/state?after=-1", None, 422, "after", "-1"),
    # Pydantic's lax integers read these as 10, 1 and 1: an id is its decimal digits
    ("GET", "/api/orders/1_0", None, 422, "order_id", "1_0"),
    ("GET", "/api/operator/state?after=%2B1", None, 422, "after", "+1"),
    ("GET", "/api/operator/state?after=1.0", None, 422, "after", "1.0"),
    (
        "GET",
        "/api/operator/stream?after=9223372036854775808",
        None,
        422,
        "after",
        "9223372036854775808",
    ),
    (
        "POST",
        "/api/orders/9223372036854775808/cancel",
        None,
        422,
        "order_id",
        "9223372036854775808",
    ),
    ("POST", "/api/orders", b'{"flavors": ["\\udfff"]}', 422, "flavors[0]", "\\udfff"),
    (
        "POST",
        "/api/people",
        b'{"people": [{"id": "\\ud83d", "position": [1, 1, 1], "radius": 1, "timestamp": 1}]}',
        422,
        "people[0].id",
        "\\ud83d",
    ),
    ("POST", "/api/people", b'{"people": [], "timestamp": 1e400}', 422, "timestamp", "inf"),
    (
        "POST",
        "/api/people",
        b'{"people": [{"id": 99999999999999999999999999, "position": '
        b'[1, 1, 1], "radius": 1, "timestamp": 1}]}',
        422,
        "people[0].timestamp",
        1.0,
    ),
    (
        "POST",
        "/api/orders",
        b'{"flavors": ["vanilla"], "name": "\xed\xa0\x80"}',
        400,
        "body",
        None,
    ),  # a surrogate encoded in the bytes: not UTF-8, not JSON
]


@pytest.mark.parametrize(
    ("method", "url", "body", "status", "field", "value"),
    CRAFTED,
    ids=[f"{m} {u[:40]} {(b or b'')[:24]!r}" for m, u, b, *_ in CRAFTED],
)
def test_crafted_requests_are_refused_and_the_connection_stays_open(
    server: ShopServer,
    method: str,
    url: str,
    body: bytes | None,
    status: int,
    field: str,
    value: object,
) -> None:
    with httpx.Client(base_url=server.url, timeout=10, headers=op()) as c:
        first = c.get("/api/health")
        r = c.request(method, url, content=body)
        assert r.status_code == status, r.text
        e = r.json()
        assert set(e) == ERROR_KEYS and e["field"] == field, e
        if value is not None:
            assert e["value"] == value
        assert "\n" not in e["error"] and field in e["error"] and e["allowed"] in e["error"]
        r.content.decode("utf-8")  # strict UTF-8 on the wire
        after = c.get("/api/health")  # the next request, on the same connection
        assert after.status_code == 200
        assert _connection(first) == _connection(r) == _connection(after)


def test_the_refusal_names_the_field_value_and_allowed(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    e = c.post("/api/orders", content=b'{"flavors": ["vanilla"], "name": "\\ud800"}').json()
    assert e["error"] == (
        "POST /api/orders.name = '\\ud800' is invalid; allowed: text of at "
        "most 40 characters, no control characters (optional; null: none)"
    )
    e = c.get("/api/orders/9223372036854775808").json()
    assert e["allowed"] == "an order id, 1 to 2^63 − 1"
    e = c.post("/api/orders", json={"flavors": ["vanilla"], "size": "xl"}).json()
    assert "size = 'xl' is not a field; allowed: flavors, name" in e["error"]
    e = c.post("/api/orders", json={"name": "Ada"}).json()
    assert e["field"] == "flavors" and e["value"] is None and "is missing" in e["error"]
    e = c.post(
        "/api/people",
        json={
            "people": [{"id": "p", "position": [0, 0, 0], "radius": 0.2, "timestamp": 1, "v": 2}]
        },
    ).json()
    assert e["field"] == "people[0].v" and e["allowed"] == "id, position, radius, timestamp"
    long = "x" * 5000
    e = c.post("/api/orders", json={"flavors": [long]}).json()
    assert e["field"] == "flavors[0]" and e["value"] == "x" * 200 + "…"  # shown, not echoed
    assert len(e["error"]) < 600


def test_unknown_paths_and_methods_have_the_error_shape(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    r = c.get("/redoc")  # there is no ReDoc: /docs is Swagger UI
    assert r.status_code == 404 and set(r.json()) == ERROR_KEYS and r.json()["field"] == "path"
    r = c.delete("/api/orders/1")
    assert r.status_code == 405 and r.json()["field"] == "method" and r.headers["allow"] == "GET"
    r = c.get("/api/operator/stats", headers={"Authorization": b"Bearer \xff"})
    assert r.status_code == 401 and set(r.json()) == ERROR_KEYS


def test_openapi_has_a_schema_for_every_body_and_answer(server: ShopServer) -> None:
    spec = httpx.get(server.url + "/openapi.json", timeout=10).json()
    schemas = spec["components"]["schemas"]
    assert {
        "OrderIn",
        "PeopleFrameIn",
        "PersonIn",
        "OrderView",
        "Menu",
        "Wait",
        "Health",
        "PeopleAck",
        "OperatorState",
        "ArmView",
        "Event",
        "Stats",
        "ErrorReply",
    } <= set(schemas)
    assert "HTTPValidationError" not in schemas  # FastAPI's own 422 shape is not ours
    ops = [(m, p, o) for p, item in spec["paths"].items() for m, o in item.items()]
    assert len(ops) == 22
    for method, path, o in ops:
        ok = o["responses"].get("201") or o["responses"]["200"]
        content = ok["content"]
        if "application/octet-stream" in content:  # a flight recording: a file, not JSON
            assert path == "/api/orders/{order_id}/recording"
            assert "401" in o["responses"] and "404" in o["responses"]
            continue
        if "text/event-stream" in content:
            assert path.endswith(("/events", "/stream"))
            continue
        ref = content["application/json"]["schema"]["$ref"]  # a model, never {}
        assert schemas[ref.rsplit("/", 1)[1]]["properties"], (method, path)
        for code, resp in o["responses"].items():
            if code[0] == "4":
                assert resp["content"]["application/json"]["schema"]["$ref"].endswith(
                    "/ErrorReply"
                ), (method, path, code)
        if method == "post" and path in ("/api/orders", "/api/people"):
            body = o["requestBody"]["content"]["application/json"]["schema"]["$ref"]
            assert body.endswith(("/OrderIn", "/PeopleFrameIn")) and "400" in o["responses"]
        if path.startswith("/api/operator") or path.endswith(
            ("/cancel", "/collected", "/recording")
        ):
            assert o["security"] == [{"HTTPBearer": []}] and "401" in o["responses"]
    order = schemas["OrderIn"]
    assert order["additionalProperties"] is False and order["required"] == ["flavors"]
    assert order["properties"]["flavors"]["maxItems"] == 3
    assert schemas["PersonIn"]["properties"]["radius"]["exclusiveMinimum"] == 0
    params = {p["name"]: p for p in spec["paths"]["/api/operator/state"]["get"]["parameters"]}
    assert params["after"]["schema"]["maximum"] == 2**63 - 1


def test_docs_is_swagger_ui_served_from_the_package(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=10)
    page = c.get("/docs")
    assert (
        page.status_code == 200 and "default-src 'self'" in page.headers["content-security-policy"]
    )
    assets = re.findall(r'(?:src|href)="(/docs/[^"]+)"', page.text)
    assert set(assets) == {"/docs/swagger-ui.css", "/docs/swagger-ui-bundle.js", "/docs/init.js"}
    sums = dict(
        line.split()[::-1]
        for line in re.findall(
            r"^[0-9a-f]{64}  \S+$", (VENDORED / "README.md").read_text("utf-8"), re.M
        )
    )
    assert set(sums) == {
        "swagger-ui-bundle.js",
        "swagger-ui.css",
        "LICENSE",
        "NOTICE",
        "swagger-ui-bundle.js.LICENSE.txt",
    }
    for name, digest in sums.items():  # unchanged copies of swagger-ui-dist, in the package
        r = c.get(f"/docs/{name}")
        assert r.status_code == 200 and hashlib.sha256(r.content).hexdigest() == digest, name
        packaged = resources.files("conebot.shop").joinpath("apidocs", name).read_bytes()
        assert packaged == r.content
    init = c.get("/docs/init.js").text
    assert 'url: "/openapi.json"' in init and "validatorUrl: null" in init  # nothing remote
    assert c.get("/docs/swagger-ui-bundle.js.map").status_code == 404  # no source maps shipped
    assert "Apache License" in c.get("/docs/LICENSE").text
