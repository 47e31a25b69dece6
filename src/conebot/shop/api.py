"""The shop's HTTP face: the JSON API (version 1), the live streams and the two pages.

The API's routes are grouped by audience: the customer's (:mod:`conebot.shop.api_customer`,
open), the vision system's (:mod:`conebot.shop.api_vision`) and the operator's
(:mod:`conebot.shop.api_operator`: ``Authorization: Bearer TOKEN``, compared in constant time; a
wrong or missing token is 401 and changes nothing). Every body and answer has a Pydantic model
(:mod:`conebot.shop.models`, :mod:`conebot.shop.views`), so ``/openapi.json`` describes them
all; ``/docs`` shows it with Swagger UI, served from this package (offline; there is no
``/redoc``). Refusals (:mod:`conebot.shop.routing`) share one shape, ``{"error", "field",
"value", "allowed"}``: a body that is not JSON is 400; a bad field, parameter or header 422; a
body over :data:`~conebot.shop.web.MAX_BODY_BYTES` 413; an unknown order 404; an
``Idempotency-Key`` reused with another body 409. Live status is server-sent events
(``/api/orders/{id}/events``; the operator's ``/api/operator/stream``). Requires the ``shop``
extra (FastAPI, uvicorn); :func:`create_app` is the only entry.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import resources

from fastapi import FastAPI
from fastapi.responses import HTMLResponse, Response

from conebot.errors import InputError
from conebot.shop.api_customer import API_VERSION, customer_routes
from conebot.shop.api_operator import operator_routes
from conebot.shop.api_views import view_routes
from conebot.shop.api_vision import vision_routes
from conebot.shop.routing import SafeJSONResponse, error_reply, install_error_replies
from conebot.shop.service import Shop
from conebot.shop.web import BodyLimit

STATIC = {
    "kiosk.js": "text/javascript",
    "operator.js": "text/javascript",
    "shop.css": "text/css",
    "common.js": "text/javascript",
    "view3d.js": "text/javascript",
    "oplog.js": "text/javascript",
    "opchart.js": "text/javascript",
    "kiosklive.js": "text/javascript",
}
DOCS_ASSETS = {
    "swagger-ui-bundle.js": "text/javascript",
    "swagger-ui.css": "text/css",
    "init.js": "text/javascript",
    "LICENSE": "text/plain",
    "NOTICE": "text/plain",
    "swagger-ui-bundle.js.LICENSE.txt": "text/plain",
}
"""What ``/docs/{name}`` serves from ``apidocs/``: Swagger UI (vendored) and its licenses."""
CSP = "default-src 'self'; img-src 'self' data:; object-src 'none'; base-uri 'none'"
TAGS = [
    {"name": "meta", "description": "Liveness."},
    {"name": "customer", "description": "The kiosk: menu, wait, orders, live status."},
    {"name": "vision", "description": "The vision system: tracked people, live."},
    {"name": "operator", "description": "Bearer token: control, queue, state, stats."},
]
_error = error_reply


def create_app(shop: Shop, token: str) -> FastAPI:
    """The FastAPI app of one shop; the executor runs while the app is served.

    Args:
        shop: The shop (not started: the app's lifespan starts and closes it).
        token: The operator's bearer token (non-empty).
    """
    if not token:
        raise InputError.invalid("token", token, "a non-empty operator token", "shop")

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        shop.hub.loop = asyncio.get_running_loop()
        shop.start()
        yield
        shop.close()

    app = FastAPI(
        title="conebot shop",
        version=API_VERSION,
        lifespan=lifespan,
        docs_url=None,
        redoc_url=None,
        openapi_tags=TAGS,
        default_response_class=SafeJSONResponse,
        redirect_slashes=False,  # "/api/orders/" is 404, not a redirect
        description="Orders for a soft-serve robot: a kiosk, an operator, a queue "
        "that survives a crash, live status, live safety. Every "
        "refusal is an ErrorReply: `error`, `field`, `value`, "
        "`allowed`.",
    )
    app.add_middleware(BodyLimit)  # type: ignore[arg-type]
    install_error_replies(app)  # outermost: a last resort for what no handler expected
    app.include_router(customer_routes(shop))
    app.include_router(vision_routes(shop))
    scene = view_routes(app, shop, token)
    app.include_router(operator_routes(shop, token, scene.arm))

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
        return _page("docs.html", "apidocs")

    @app.get("/docs/{name}", include_in_schema=False)
    def docs_asset(name: str) -> Response:
        if name not in DOCS_ASSETS:
            return _error(
                404, f"no file {name!r} under /docs", "name", name, ", ".join(DOCS_ASSETS)
            )
        data = resources.files("conebot.shop").joinpath("apidocs", name).read_bytes()
        return Response(
            data,
            media_type=DOCS_ASSETS[name],
            headers={"Cache-Control": "max-age=86400", "X-Content-Type-Options": "nosniff"},
        )

    return app


def _page(name: str, folder: str = "static") -> HTMLResponse:
    text = resources.files("conebot.shop").joinpath(folder, name).read_text("utf-8")
    return HTMLResponse(
        text, headers={"Content-Security-Policy": CSP, "X-Content-Type-Options": "nosniff"}
    )
