"""No request gets a 500: hypothesis fuzzes every endpoint of a real server process.

Bodies (near-valid orders and people frames, any JSON value, NaN, lone surrogates, bytes that
are not UTF-8), headers (Content-Type, Authorization, Idempotency-Key, any other), query
strings and path parameters (ids past SQLite's 64 bits, text, percent-encoded bytes), and every
method on every path. Each request must be answered 2xx or 4xx — a refusal in the one error
shape — and the next request (``GET /api/health``) must be served *on the same connection*
unless the answer said ``Connection: close``. What httpx itself refuses to send (a CR in a
header) is skipped. Requests httpx cannot make — a Content-Length that disagrees with the
body, bytes that are not HTTP — go over a raw socket. At the end the server's log must hold
no traceback.

Each family runs :data:`EXAMPLES` examples (``CONEBOT_FUZZ_EXAMPLES`` to change; derandomized,
so a run is repeatable); the statuses seen are printed with ``-s``.
"""

from __future__ import annotations

import json
import os
import re
import socket
import time
from collections import Counter
from collections.abc import Iterator
from typing import Any
from urllib.parse import quote

import httpx
import pytest
from hypothesis import HealthCheck, given, reject, settings
from hypothesis import strategies as st

from tests.shop.conftest import TOKEN, ShopServer
from tests.shop.crashing import TINY

EXAMPLES = int(os.environ.get("CONEBOT_FUZZ_EXAMPLES", "60"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.filter_too_much,
    ],
)
ERROR_KEYS = {"error", "field", "value", "allowed"}
STREAMS = ("/events", "/stream")
SEEN: Counter[tuple[str, int]] = Counter()
"""(family, status) of every fuzzed request."""

MENU = ["vanilla", "chocolate", "mango"]
ODD = list('\ud800\udfff\ud83d\x00\x7f\u202e\ufeff\u00a0\n"\\')
chars = st.characters(exclude_categories=()) | st.sampled_from(ODD)
texts = st.sampled_from(
    ["\ud800", "Ada\udfff", "\ud83d\ude00", "\ud83d", "x" * 41, "a\x00b", ""]
) | st.text(chars, max_size=48)
big_ints = st.sampled_from([2**63 - 1, 2**63, -(2**63) - 1, 2**64, 10**30, -1, 0])
scalars = (
    st.none()
    | st.booleans()
    | st.integers()
    | big_ints
    | texts
    | st.floats(allow_nan=True, allow_infinity=True)
)
keys = (
    st.sampled_from(["flavors", "name", "people", "timestamp", "id", "position", "radius", "size"])
    | texts
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=4),
    max_leaves=12,
)


class Now:
    """A timestamp ``offset`` seconds from the moment the request is sent."""

    def __init__(self, offset: float) -> None:
        self.offset = offset


def _one_wrong(
    valid: st.SearchStrategy[dict[str, Any]], fields: list[str]
) -> st.SearchStrategy[dict[str, Any]]:
    """A valid object with one field set to any value (the checks behind the first run)."""
    return st.tuples(valid, st.sampled_from(fields), values).map(lambda a: {**a[0], a[1]: a[2]})


stamps = st.floats(-1.0, 1.0).map(Now) | scalars
good_order = st.fixed_dictionaries(
    {"flavors": st.lists(st.sampled_from(MENU), min_size=1, max_size=3)},
    optional={"name": st.text(max_size=40) | st.none()},
)
flavor = st.sampled_from([*MENU, "Vanilla", "  mango ", "pistachio", ""]) | texts | scalars
orders = (
    good_order
    | _one_wrong(good_order, ["flavors", "name", "size"])
    | st.tuples(good_order, flavor).map(
        lambda a: {**a[0], "flavors": [*a[0]["flavors"][:2], a[1]]}
    )  # one flavor wrong
    | st.fixed_dictionaries(
        {"flavors": st.lists(flavor, max_size=4) | values}, optional={"name": texts | scalars}
    )
)
good_person = st.fixed_dictionaries(
    {
        "id": st.sampled_from(["p1", "p2", 7]),
        "radius": st.floats(0.05, 1.0),
        "position": st.lists(st.floats(-3, 3), min_size=3, max_size=3),
        "timestamp": st.floats(-0.05, 0.0).map(Now),
    }
)
person = (
    good_person
    | _one_wrong(good_person, ["id", "position", "radius", "timestamp", "v"])
    | st.fixed_dictionaries(
        {
            "timestamp": stamps,
            "radius": st.floats(-1, 6) | scalars,
            "id": texts | scalars,
            "position": st.lists(st.floats(-3, 3) | scalars, min_size=2, max_size=4),
        }
    )
)
good_frame = st.fixed_dictionaries(
    {
        "people": st.lists(good_person, max_size=2, unique_by=lambda p: str(p["id"])),
        "timestamp": st.floats(-0.05, 0.0).map(Now),
    }
)
frames = (
    good_frame
    | _one_wrong(good_frame, ["people", "timestamp", "extra"])
    | st.fixed_dictionaries(
        {"people": st.lists(person, max_size=3)}, optional={"timestamp": stamps}
    )
)


def _resolve(v: Any) -> Any:
    if isinstance(v, Now):
        return time.time() + v.offset
    if isinstance(v, dict):
        return {k: _resolve(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_resolve(x) for x in v]
    return v


def _encode(v: Any, ascii_only: bool) -> bytes:
    """JSON text of ``v`` (NaN and lone surrogates kept: the server must refuse them)."""
    text = json.dumps(_resolve(v), ensure_ascii=ascii_only)
    return text.encode("utf-8", "surrogatepass")


def _encoded(v: st.SearchStrategy[Any]) -> st.SearchStrategy[bytes]:
    return st.tuples(v, st.booleans()).map(lambda a: _encode(*a))


bodies = _encoded(orders | frames | values) | st.binary(max_size=64) | st.just(b"")
order_bodies = _encoded(good_order) | _encoded(orders) | bodies
"""A third of them valid orders, so that the fuzz reaches SQLite and the queue too."""
frame_bodies = _encoded(good_frame) | _encoded(frames) | bodies
content_types = st.sampled_from(
    [
        "application/json",
        "text/plain",
        "application/x-www-form-urlencoded",
        "multipart/form-data; boundary=x",
        "application/json; charset=latin-1",
        "application/+json",
        "",
        "*/*",
    ]
) | st.binary(max_size=40)
header_values = st.binary(max_size=60) | texts.map(lambda s: s.encode("utf-8", "surrogatepass"))
idempotency_keys = (
    st.none() | st.text("abc-123", min_size=1, max_size=6).map(str.encode) | header_values
)
"""Absent, short valid keys that recur (a replay or a 409), or any bytes."""
auth = (
    st.sampled_from(
        [
            f"Bearer {TOKEN}".encode(),
            b"Bearer",
            b"Bearer ",
            b"bearer x",
            f"Basic {TOKEN}".encode(),
            f"Bearer {TOKEN} ".encode(),
        ]
    )
    | header_values
)
segments = (
    st.integers().map(str)
    | big_ints.map(str)
    | texts.map(lambda s: quote(s, safe="", errors="surrogatepass"))
)
ENDPOINTS = [
    ("GET", "/api/health"),
    ("GET", "/api/menu"),
    ("GET", "/api/wait"),
    ("POST", "/api/orders"),
    ("GET", "/api/orders/{id}"),
    ("GET", "/api/orders/{id}/events"),
    ("POST", "/api/people"),
    ("POST", "/api/operator/pause"),
    ("POST", "/api/operator/resume"),
    ("POST", "/api/operator/stop"),
    ("POST", "/api/operator/estop"),
    ("POST", "/api/orders/{id}/cancel"),
    ("POST", "/api/orders/{id}/collected"),
    ("GET", "/api/operator/stats"),
    ("GET", "/api/operator/state"),
    ("GET", "/api/operator/stream"),
    ("GET", "/"),
    ("GET", "/operator"),
    ("GET", "/docs"),
    ("GET", "/docs/{id}"),
    ("GET", "/static/{id}"),
    ("GET", "/openapi.json"),
    ("GET", "/api/board"),
    ("GET", "/api/operator/cell"),
    ("GET", "/api/operator/replay/{id}"),
    ("GET", "/api/operator/hourly"),
    ("GET", "/api/operator/events"),
    ("GET", "/api/orders/{id}/recording"),
    ("GET", "/static/vendor/{id}"),
]


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ShopServer]:
    srv = ShopServer(tmp_path_factory.mktemp("fuzz") / "shop.sqlite", speed=400, cell=TINY)
    srv.start()
    yield srv
    srv.stop()
    log = srv.proc.stderr.read().decode("utf-8", "replace") if srv.proc and srv.proc.stderr else ""
    print(
        f"\nfuzz: {sum(SEEN.values())} requests; statuses by family: "
        + "; ".join(f"{fam} {code}×{n}" for (fam, code), n in sorted(SEEN.items()))
    )
    assert "Traceback" not in log and "Exception in ASGI" not in log, log[-4000:]


@pytest.fixture(scope="module")
def client(server: ShopServer) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=10) as c:  # one keep-alive connection
        yield c


def _addr(r: httpx.Response) -> Any:
    return r.extensions["network_stream"].get_extra_info("client_addr")


def _check(
    c: httpx.Client,
    family: str,
    method: str,
    url: str,
    *,
    body: bytes | None = None,
    headers: dict[str, bytes] | None = None,
) -> int:
    """Send one request; assert it is answered < 500 in the error shape and that the next
    request on the same connection is served. Returns the status."""
    stream = url.split("?")[0].endswith(STREAMS)
    try:
        with c.stream(method, url, content=body, headers=headers) as r:
            if stream and r.status_code == 200:  # endless: look at its start, then hang up
                next(r.iter_raw(), b"")
                SEEN[family, r.status_code] += 1
                return 200
            r.read()
    except (
        httpx.LocalProtocolError,
        httpx.InvalidURL,
        httpx.UnsupportedProtocol,
        UnicodeEncodeError,
    ):
        SEEN["not sent (httpx refused)", 0] += 1
        reject()  # httpx will not send this request
    SEEN[family, r.status_code] += 1
    assert 200 <= r.status_code < 300 or 400 <= r.status_code < 500, (
        method,
        url,
        body,
        headers,
        r.text,
    )
    if r.status_code >= 400 and method != "HEAD":
        assert set(r.json()) == ERROR_KEYS, r.text
        r.content.decode("utf-8")
    closes = r.headers.get("connection", "").lower() == "close"
    SEEN["closed by the server", 0] += closes
    h = c.get("/api/health")
    assert h.status_code == 200
    if not closes:
        assert _addr(h) == _addr(r), "the connection was dropped after " + repr((method, url))
    return r.status_code


@FUZZ
@given(body=order_bodies, ctype=content_types, key=idempotency_keys)
def test_fuzz_order_bodies(
    client: httpx.Client, body: bytes, ctype: bytes | str, key: bytes | None
) -> None:
    headers = {"Content-Type": ctype if isinstance(ctype, bytes) else ctype.encode()}
    if key is not None:
        headers["Idempotency-Key"] = key
    _check(client, "POST /api/orders", "POST", "/api/orders", body=body, headers=headers)


@FUZZ
@given(body=frame_bodies, ctype=content_types)
def test_fuzz_people_frames(client: httpx.Client, body: bytes, ctype: bytes | str) -> None:
    headers = {"Content-Type": ctype if isinstance(ctype, bytes) else ctype.encode()}
    _check(client, "POST /api/people", "POST", "/api/people", body=body, headers=headers)


@FUZZ
@given(
    ep=st.sampled_from([e for e in ENDPOINTS if "{id}" in e[1]]),
    seg=segments,
    authorized=st.booleans(),
)
def test_fuzz_path_parameters(
    client: httpx.Client, ep: tuple[str, str], seg: str, authorized: bool
) -> None:
    method, path = ep
    headers = {"Authorization": f"Bearer {TOKEN}".encode()} if authorized else None
    _check(client, "path", method, path.replace("{id}", seg), headers=headers)


@FUZZ
@given(
    ep=st.sampled_from(
        [
            "/api/wait",
            "/api/operator/state",
            "/api/operator/stream",
            "/api/operator/estop",
            "/api/menu",
            "/api/operator/events",
        ]
    ),
    params=st.lists(
        st.tuples(
            st.sampled_from(["flavors", "after", "release", "order_id", "kind"]) | texts,
            segments | texts,
        ),
        max_size=5,
    ),
)
def test_fuzz_query_strings(client: httpx.Client, ep: str, params: list[tuple[str, str]]) -> None:
    q = "&".join(
        f"{quote(k, errors='surrogatepass')}={quote(v, errors='surrogatepass')}" for k, v in params
    )
    method = "POST" if ep.endswith("estop") else "GET"
    headers = {"Authorization": f"Bearer {TOKEN}".encode()}
    _check(client, "query", method, f"{ep}?{q}" if q else ep, headers=headers)


@FUZZ
@given(
    ep=st.sampled_from(ENDPOINTS),
    seg=segments,
    authorization=st.none() | auth,
    ctype=st.none() | content_types,
    key=st.none() | header_values,
    other=st.dictionaries(
        st.text("abcdefghijklmnopqrstuvwxyz-", min_size=1, max_size=12), header_values, max_size=3
    ),
    body=st.none() | bodies,
)
def test_fuzz_headers(
    client: httpx.Client,
    ep: tuple[str, str],
    seg: str,
    authorization: bytes | None,
    ctype: bytes | str | None,
    key: bytes | None,
    other: dict[str, bytes],
    body: bytes | None,
) -> None:
    method, path = ep
    headers = {
        k: v
        for k, v in other.items()
        if k not in ("content-length", "host", "transfer-encoding", "connection")
    }
    for name, v in (
        ("Authorization", authorization),
        ("Content-Type", ctype),
        ("Idempotency-Key", key),
    ):
        if v is not None:
            headers[name] = v if isinstance(v, bytes) else v.encode()
    _check(client, "headers", method, path.replace("{id}", seg), body=body, headers=headers)


@FUZZ
@given(
    ep=st.sampled_from(ENDPOINTS),
    seg=st.sampled_from(["1", "kiosk.js", "init.js"]),
    method=st.sampled_from(["GET", "POST", "PUT", "PATCH", "DELETE", "OPTIONS", "HEAD"]),
    body=st.none() | bodies,
)
def test_fuzz_methods(
    client: httpx.Client, ep: tuple[str, str], seg: str, method: str, body: bytes | None
) -> None:
    headers = {"Authorization": f"Bearer {TOKEN}".encode()}
    _check(client, "method", method, ep[1].replace("{id}", seg), body=body, headers=headers)


RAW = [
    b"POST /api/orders HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n\r\n"
    b'{"flavors": ["vanilla"]}',  # shorter than the body: the rest is not HTTP
    b'POST /api/orders HTTP/1.1\r\nHost: x\r\nContent-Length: 100\r\n\r\n{"flavors"',
    b"POST /api/orders HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\nContent-Length: 6\r\n\r\n{}",
    b"POST /api/orders HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n{}",
    b"POST /api/orders HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n{}",
    b"POST /api/orders HTTP/1.1\r\nHost: x\r\nContent-Length: 99999999999999999999999\r\n\r\n{}",
    b"POST /api/orders HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n{}\r\n0\r\n",
    b"POST /api/people HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\nContent-Length: 2\r\n"
    b"\r\n2\r\n{}\r\n0\r\n\r\n",
    b"GET /api/orders/\xff HTTP/1.1\r\nHost: x\r\n\r\n",
    b"GET /api/orders/1 HTTP/1.1\r\nHost: x\r\nX-Long: " + b"a" * 70_000 + b"\r\n\r\n",
    b"GET /api/operator/state HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer \xff\xfe\r\n\r\n",
    b"GET /api/health HTTP/9.9\r\nHost: x\r\n\r\n",
    b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03",  # a TLS hello on the plain port
]


@pytest.mark.parametrize("raw", RAW, ids=[r[:40].decode("latin-1") for r in RAW])
def test_raw_requests_httpx_cannot_send(server: ShopServer, raw: bytes) -> None:
    with socket.create_connection(("127.0.0.1", server.port), timeout=5) as s:
        s.sendall(raw)
        s.settimeout(1.0)  # a kept-open connection: what came in a second is the answer
        if b"Content-Length: 100" in raw:
            s.shutdown(socket.SHUT_WR)  # the client gives up before its body is complete
        got = b""
        try:
            while chunk := s.recv(65536):
                got += chunk
        except TimeoutError:
            pass
    statuses = [
        int(line.split()[1]) for line in got.split(b"\r\n") if line.startswith(b"HTTP/1.1 ")
    ]
    SEEN["raw", statuses[0] if statuses else 0] += 1
    assert all(code < 500 for code in statuses), got[:500]
    assert httpx.get(server.url + "/api/health", timeout=5).status_code == 200


def test_every_route_of_the_api_is_fuzzed(server: ShopServer) -> None:
    spec = httpx.get(server.url + "/openapi.json", timeout=10).json()
    routes = {
        (m.upper(), re.sub(r"\{\w+\}", "{id}", p))
        for p, item in spec["paths"].items()
        for m in item
    }
    assert routes <= set(ENDPOINTS), routes - set(ENDPOINTS)


def test_the_fuzz_reached_every_endpoint_with_answers_and_refusals() -> None:
    """Guards the fuzz itself: it got both answers and refusals (it is not all 404s)."""
    if not SEEN:
        pytest.skip("run with the fuzz tests")
    codes: Counter[int] = Counter()
    for (_, code), n in SEEN.items():
        codes[code] += n
    assert codes[200] + codes[201] > 0.05 * sum(codes.values()), codes
    assert codes[422] > 0 and codes[400] > 0 and codes[401] > 0 and codes[404] > 0, codes
    assert not [c for c in codes if c >= 500], codes
    for family, ok in (("POST /api/orders", 201), ("POST /api/people", 200)):
        assert SEEN[family, ok] > 0, (family, SEEN)  # the bodies got past validation too
