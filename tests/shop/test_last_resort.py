"""The last resort: an exception no handler expected is a JSON 500 in the error shape, logged,
and the connection it came on stays open (uvicorn's own answer closed it, so the client's
next request on a kept-open connection was reset). A real uvicorn server, in a thread."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator

import httpx
import pytest
import uvicorn
from fastapi import FastAPI
from fastapi.responses import StreamingResponse

from conebot.shop.routing import install_error_replies
from tests.shop.conftest import free_port

ERROR_KEYS = {"error", "field", "value", "allowed"}


class Boom(Exception):  # noqa: N818 - a name the log can be searched for
    pass


def _app() -> FastAPI:
    app = FastAPI()
    install_error_replies(app)

    @app.get("/ok")
    def ok() -> dict[str, bool]:
        return {"ok": True}

    @app.get("/boom")
    def boom() -> dict[str, bool]:
        raise Boom("\ud800 a lone surrogate in the message too")

    @app.get("/late")
    def late() -> StreamingResponse:
        def gen() -> Iterator[bytes]:
            yield b"begun"
            raise Boom("after the answer began")

        return StreamingResponse(gen())

    return app


@pytest.fixture(scope="module")
def url() -> Iterator[str]:
    port = free_port()
    server = uvicorn.Server(
        uvicorn.Config(_app(), host="127.0.0.1", port=port, log_level="critical", lifespan="off")
    )
    t = threading.Thread(target=server.run, daemon=True)
    t.start()
    t0 = time.monotonic()
    while not server.started and time.monotonic() - t0 < 30:
        time.sleep(0.02)
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    t.join(10)


def _addr(r: httpx.Response) -> object:
    return r.extensions["network_stream"].get_extra_info("client_addr")


def test_an_unexpected_exception_is_a_json_500_and_the_connection_stays_open(
    url: str, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.ERROR, "conebot.shop"), httpx.Client(base_url=url) as c:
        first = c.get("/ok")
        r = c.get("/boom")
        after = c.get("/ok")
        addrs = {_addr(first), _addr(r), _addr(after)}
    assert r.status_code == 500 and set(r.json()) == ERROR_KEYS
    assert r.json()["error"] == "internal error (Boom, logged): the request was not carried out"
    assert after.status_code == 200 and after.json() == {"ok": True}
    assert len(addrs) == 1  # one connection: not reset
    assert any("GET /boom" in rec.getMessage() and rec.exc_info for rec in caplog.records)


def test_an_exception_after_the_answer_began_cuts_it_short(url: str) -> None:
    with httpx.Client(base_url=url) as c:
        with pytest.raises(httpx.RemoteProtocolError):  # the body ends early: not a clean 200
            c.get("/late")
        assert c.get("/ok").status_code == 200  # a new connection serves the next one
