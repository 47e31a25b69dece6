"""The shop's HTTP face: the JSON API (version 1), the live streams and the two pages.

Customer endpoints are open; operator endpoints need ``Authorization: Bearer TOKEN``, compared
in constant time (a wrong or missing token is 401 and changes nothing). Bad input is 422 with
``field``, ``value`` and ``allowed``; malformed JSON 400; a body over :data:`MAX_BODY_BYTES`
413; an ``Idempotency-Key`` reused with another body 409. OpenAPI is at ``/openapi.json``
and, readable offline, at ``/docs``. Live status is server-sent events
(``/api/orders/{id}/events``; the operator's ``/api/operator/stream``).

Requires the ``shop`` extra (FastAPI, uvicorn); :func:`create_app` is the only entry.
"""

from __future__ import annotations

import asyncio
import hmac
import html
import json
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import resources
from typing import Any

from fastapi import Depends, FastAPI, Query, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response, StreamingResponse
from starlette.concurrency import run_in_threadpool

from conebot.errors import InputError
from conebot.shop import api_views
from conebot.shop.service import Shop
from conebot.shop.store import TERMINAL, IdempotencyConflictError
from conebot.shop.web import BodyLimit, jsonable

API_VERSION = "1"
MAX_KEY_CHARS = 200
KEEPALIVE_S = 15.0
OPERATOR_FRAME_S = 0.25
"""The operator stream sends the arm's state at least this often while it works [s]."""
STATIC = {"kiosk.js": "text/javascript", "operator.js": "text/javascript",
          "shop.css": "text/css", "common.js": "text/javascript",
          "view3d.js": "text/javascript", "oplog.js": "text/javascript",
          "opchart.js": "text/javascript"}  # fmt: skip
CSP = "default-src 'self'; img-src 'self' data:; object-src 'none'; base-uri 'none'"

def _error(status: int, message: str, field: str = "", value: Any = None,
           allowed: str = "") -> JSONResponse:  # fmt: skip
    return JSONResponse({"error": message, "field": field, "value": jsonable(value),
                         "allowed": allowed}, status_code=status)  # fmt: skip


def _reject_constant(name: str) -> Any:
    raise InputError.invalid("body", name, "JSON numbers are finite (no NaN or Infinity)",
                             "request")  # fmt: skip


async def _json_body(request: Request) -> Any:
    raw = await request.body()
    try:
        return json.loads(raw.decode("utf-8"), parse_constant=_reject_constant)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError.invalid("body", raw[:80].decode("utf-8", "replace"),
                                 f"a JSON object ({exc})", "request") from None  # fmt: skip


def _sse(event: str, data: Any, eid: int | None = None) -> str:
    head = f"id: {eid}\n" if eid is not None else ""
    return f"{head}event: {event}\ndata: {json.dumps(jsonable(data))}\n\n"


def create_app(shop: Shop, token: str) -> FastAPI:
    """The FastAPI app of one shop; the executor runs while the app is served.

    Args:
        shop: The shop (not started: the app's lifespan starts and closes it).
        token: The operator's bearer token (non-empty).
    """
    if not token:
        raise InputError.invalid("token", token, "a non-empty operator token", "shop")
    secret = token.encode()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        shop.hub.loop = asyncio.get_running_loop()
        shop.start()
        yield
        shop.close()

    app = FastAPI(title="conebot shop", version=API_VERSION, lifespan=lifespan, docs_url=None,
                  redoc_url=None,
                  description="Orders for a soft-serve robot: a kiosk, an operator, a queue "
                              "that survives a crash, live status, live safety.")  # fmt: skip
    app.add_middleware(BodyLimit)  # type: ignore[arg-type]

    @app.exception_handler(InputError)
    async def _bad_input(request: Request, exc: InputError) -> JSONResponse:
        return _error(422, str(exc), exc.name, exc.value, exc.allowed)

    @app.exception_handler(IdempotencyConflictError)
    async def _conflict(request: Request, exc: IdempotencyConflictError) -> JSONResponse:
        return _error(409, str(exc), "Idempotency-Key")

    def operator(request: Request) -> None:
        got = request.headers.get("authorization", "")
        scheme, _, given = got.partition(" ")
        if not (scheme.lower() == "bearer" and hmac.compare_digest(given.encode(), secret)):
            raise _UnauthorizedError

    @app.exception_handler(_UnauthorizedError)
    async def _unauth(request: Request, exc: Exception) -> JSONResponse:
        r = _error(401, "operator endpoint: missing or wrong bearer token",
                   "Authorization", None, "Bearer <operator token>")  # fmt: skip
        r.headers["WWW-Authenticate"] = "Bearer"
        return r

    op = [Depends(operator)]

    @app.exception_handler(_NotFoundError)
    async def _missing(request: Request, exc: _NotFoundError) -> JSONResponse:
        return _error(404, exc.args[0], "order_id", exc.args[1], "an existing order id")

    def order_or_404(order_id: int) -> Any:
        o = shop.store.get(order_id)
        if o is None:
            raise _NotFoundError(f"order_id = {order_id} is not an order; allowed: an existing "
                            "order id", order_id)
        return o

    @app.get("/api/health", tags=["meta"])
    def health() -> dict[str, Any]:
        """Liveness: the API version and the cell."""
        return {"ok": True, "api": API_VERSION, "cell": shop.cell.name, "speed": shop.speed}

    @app.get("/api/menu", tags=["customer"])
    def menu() -> dict[str, Any]:
        """The menu (flavors in order), the most flavors per order, the cell's cycle limit."""
        return {"flavors": list(shop.cell.menu), "max_flavors": 3, "cell": shop.cell.name}

    @app.get("/api/wait", tags=["customer"])
    def wait(flavors: list[str] = Query(default=[])) -> Any:  # noqa: B008
        """The wait for an order of these flavors placed now (``?flavors=a&flavors=b``)."""
        return jsonable(shop.quote(flavors))

    @app.post("/api/orders", status_code=201, tags=["customer"], openapi_extra={
        "requestBody": {"required": True, "content": {"application/json": {"schema": {
            "type": "object", "required": ["flavors"], "additionalProperties": False,
            "properties": {"flavors": {"type": "array", "minItems": 1, "maxItems": 3,
                                       "items": {"type": "string"}},
                           "name": {"type": "string", "maxLength": 40}}}}}},
        "parameters": [{"name": "Idempotency-Key", "in": "header", "required": False,
                        "schema": {"type": "string", "maxLength": MAX_KEY_CHARS}}]})  # fmt: skip
    async def post_order(request: Request) -> JSONResponse:
        """Place an order: committed before the 201; a replayed Idempotency-Key returns the
        same order (same key, other body: 409). Answers the order id, its queue position and
        the estimated ready time from the planner's cycle times."""
        key = request.headers.get("idempotency-key")
        if key is not None and not (0 < len(key) <= MAX_KEY_CHARS and key.isprintable()):
            raise InputError.invalid("Idempotency-Key", key,
                                     f"1 to {MAX_KEY_CHARS} printable characters", "header")
        body = await _json_body(request)
        view, created = await run_in_threadpool(shop.submit, body, key)
        headers = {} if created else {"Idempotent-Replayed": "true"}
        return JSONResponse(jsonable(view), status_code=201, headers=headers)

    @app.get("/api/orders/{order_id}", tags=["customer"])
    def get_order(order_id: int) -> Any:
        """One order: status, step, position and estimate."""
        return jsonable(shop.view(order_or_404(order_id)))

    @app.get("/api/orders/{order_id}/events", tags=["customer"],
             response_class=StreamingResponse)  # fmt: skip
    async def order_events(order_id: int) -> StreamingResponse:
        """Server-sent events ``status`` for one order until it is collected or ends.

        Each frame is the order's state when it changed (frames coalesce: a step shorter
        than the stream's wake-up may not get its own frame; the event log has every one).
        """
        await run_in_threadpool(order_or_404, order_id)

        async def gen() -> AsyncIterator[str]:
            ev = shop.hub.subscribe()
            last: Any = None
            try:
                while True:
                    ev.clear()
                    o = await run_in_threadpool(order_or_404, order_id)
                    v = await run_in_threadpool(shop.view, o)
                    now = (v["status"], v["step"], v.get("position"))
                    if now != last:
                        last = now
                        yield _sse("status", v)
                    if v["status"] in TERMINAL:
                        return
                    try:
                        await asyncio.wait_for(ev.wait(), KEEPALIVE_S)
                    except TimeoutError:
                        yield ": keep-alive\n\n"
            finally:
                shop.hub.unsubscribe(ev)

        return StreamingResponse(gen(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-store"})  # fmt: skip

    @app.post("/api/people", tags=["vision"], openapi_extra={"requestBody": {"content": {
        "application/json": {"schema": {"type": "object", "properties": {
            "timestamp": {"type": "number"}, "people": {"type": "array", "items": {
                "type": "object", "required": ["id", "position", "radius", "timestamp"]}}}}}}}})
    async def post_people(request: Request) -> dict[str, Any]:
        """A frame of tracked people (id, position [m], radius [m], timestamp [Unix s]),
        up to 30 Hz; stale or malformed frames are 422 and kept out."""
        frame = shop.feed.post(await _json_body(request), time.time())
        return {"accepted": len(frame.names), "t": frame.t}

    @app.post("/api/operator/pause", tags=["operator"], dependencies=op)
    def pause() -> dict[str, Any]:
        """Brake the arm to a stop along its path and hold the queue."""
        shop.executor.set_paused(True)
        return {"paused": True}

    @app.post("/api/operator/resume", tags=["operator"], dependencies=op)
    def resume() -> dict[str, Any]:
        """Resume the arm and the queue (after a stop, a fault or an emergency stop: first the
        recovery move from where the arm is)."""
        shop.executor.set_paused(False)
        return {"paused": False}

    @app.post("/api/operator/stop", tags=["operator"], dependencies=op)
    def stop() -> dict[str, Any]:
        """Controlled stop (IEC 60204-1 category 2): the arm brakes along its path and holds;
        the order in progress fails ("stopped by the operator"); the queue is paused. Resume
        runs a verified recovery move home from where the arm is, then the queue."""
        return {"paused": True, "stopped": shop.executor.stop()}

    @app.post("/api/operator/estop", tags=["operator"], dependencies=op)
    def estop(release: bool = False) -> dict[str, Any]:
        """Emergency stop: the arm holds where it is at once (category 1; ``release=true``
        cuts the torque: category 0); the order fails; resume runs the recovery move."""
        return {"paused": True, "estopped": shop.executor.estop(release)}

    @app.post("/api/orders/{order_id}/cancel", tags=["operator"], dependencies=op)
    def cancel(order_id: int) -> Any:
        """Cancel a queued order, or the one being prepared (its cycle ends now)."""
        o = order_or_404(order_id)
        if not shop.store.transition(o.id, ("queued", "preparing"), "cancelled", time.time(),
                                     reason="cancelled by the operator",
                                     finished_at=time.time()):  # fmt: skip
            raise InputError.invalid("status", o.status, "queued or preparing", f"order {o.id}")
        shop.executor.abort(o.id, "cancelled", "cancelled by the operator")
        shop.hub.notify()
        return jsonable(shop.view(order_or_404(order_id)))

    @app.post("/api/orders/{order_id}/collected", tags=["operator"], dependencies=op)
    def collected(order_id: int) -> Any:
        """Mark a ready order collected."""
        o = order_or_404(order_id)
        if not shop.store.transition(o.id, ("ready",), "collected", time.time(),
                                     finished_at=time.time()):  # fmt: skip
            raise InputError.invalid("status", o.status, "ready", f"order {o.id}")
        shop.hub.notify()
        return jsonable(shop.view(order_or_404(order_id)))

    @app.get("/api/operator/stats", tags=["operator"], dependencies=op)
    def stats() -> Any:
        """Today's stats: served, orders/hour, cycle times, SSM delays and stops."""
        return jsonable(shop.stats())

    scene = api_views.register(app, shop, op)

    @app.get("/api/operator/state", tags=["operator"], dependencies=op)
    def state(after: int = 0) -> Any:
        """The queue, the arm, and the event log after event id ``after``."""
        return jsonable(_state(after))

    def _state(after: int) -> dict[str, Any]:
        if after <= 0:  # a new viewer: the last lines of the log
            after = max(0, shop.store.last_event_id() - 100)
        active = shop.store.orders(("queued", "preparing", "ready", "interrupted"), limit=200)
        return {"queue": [shop.view(o) for o in active], "arm": scene.arm(),
                "events": shop.store.events(after, limit=200), "stats": shop.stats()}

    @app.get("/api/operator/stream", tags=["operator"], dependencies=op,
             response_class=StreamingResponse)  # fmt: skip
    async def operator_stream(after: int = 0) -> StreamingResponse:
        """Server-sent events ``state`` (queue, arm, new log lines) on every change."""

        async def gen() -> AsyncIterator[str]:
            ev, last = shop.hub.subscribe(), after
            try:
                while True:
                    ev.clear()
                    s = await run_in_threadpool(_state, last)
                    if s["events"]:
                        last = s["events"][-1]["id"]
                    yield _sse("state", s, last)
                    try:
                        await asyncio.wait_for(ev.wait(), OPERATOR_FRAME_S if
                                               s["arm"]["order_id"] else KEEPALIVE_S)  # fmt: skip
                    except TimeoutError:
                        pass
                    await asyncio.sleep(0.05)  # at most ~20 frames a second
            finally:
                shop.hub.unsubscribe(ev)

        return StreamingResponse(gen(), media_type="text/event-stream",
                                 headers={"Cache-Control": "no-store"})  # fmt: skip

    @app.get("/", response_class=HTMLResponse, include_in_schema=False)
    def kiosk() -> HTMLResponse:
        return _page("kiosk.html")

    @app.get("/operator", response_class=HTMLResponse, include_in_schema=False)
    def operator_page() -> HTMLResponse:
        return _page("operator.html")

    @app.get("/static/{name}", include_in_schema=False)
    def static(name: str) -> Response:
        if name not in STATIC:
            return _error(404, f"no static file {name!r}", "name", name, ", ".join(STATIC))
        text = resources.files("conebot.shop").joinpath("static", name).read_text("utf-8")
        return Response(text, media_type=STATIC[name], headers={"Cache-Control": "no-cache"})

    @app.get("/docs", response_class=HTMLResponse, include_in_schema=False)
    def docs() -> HTMLResponse:
        return HTMLResponse(_docs_html(app.openapi()), headers={"Content-Security-Policy": CSP})

    return app


class _UnauthorizedError(Exception):
    pass


class _NotFoundError(Exception):
    pass


def _page(name: str) -> HTMLResponse:
    text = resources.files("conebot.shop").joinpath("static", name).read_text("utf-8")
    return HTMLResponse(text, headers={"Content-Security-Policy": CSP,
                                       "X-Content-Type-Options": "nosniff"})  # fmt: skip


def _docs_html(spec: dict[str, Any]) -> str:
    """The OpenAPI document as a plain offline page (every text escaped)."""
    e = html.escape
    rows = []
    for path, ops in spec.get("paths", {}).items():
        for method, op in ops.items():
            rows.append(f"<h3><code>{e(method.upper())} {e(path)}</code></h3>"
                        f"<pre>{e(op.get('description') or op.get('summary') or '')}</pre>")
    info = spec.get("info", {})
    return (f"<!doctype html><meta charset=utf-8><title>{e(info.get('title', ''))} API</title>"
            f"<h1>{e(info.get('title', ''))} API v{e(str(info.get('version', '')))}</h1>"
            f"<p>{e(info.get('description', ''))} Machine-readable: "
            f"<a href='/openapi.json'>/openapi.json</a>.</p>" + "".join(rows))
