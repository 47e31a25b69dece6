"""The kiosk's endpoints (open to anyone): health, menu, the wait, orders and their live status."""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated, Any

from fastapi import APIRouter, Header, Query, Response
from fastapi.responses import StreamingResponse
from pydantic import AfterValidator
from pydantic_core import PydanticCustomError
from starlette.concurrency import run_in_threadpool

from conebot.model.cell import MAX_FLAVORS
from conebot.shop.models import MAX_KEY_CHARS, OrderIn
from conebot.shop.orders import TERMINAL
from conebot.shop.routing import ERRORS, NOT_FOUND, NOT_JSON, JsonRoute, OrderId, order_or_404
from conebot.shop.service import Shop
from conebot.shop.views import ErrorReply, Health, Menu, OrderView, Wait
from conebot.shop.web import jsonable

API_VERSION = "1"
KEEPALIVE_S = 15.0
"""A quiet stream sends a comment this often [s]."""

_FlavorsQuery = Annotated[
    list[str],
    Query(
        max_length=MAX_FLAVORS,
        description=f"1 to {MAX_FLAVORS} flavors of the menu, each its own "
        "parameter: ?flavors=a&flavors=b",
    ),
]
"""``GET /api/wait``'s ``flavors``: one query parameter per flavor."""


def _printable(key: str) -> str:
    if not key.isprintable():
        raise PydanticCustomError("printable", "only printable characters are allowed")
    return key


IdempotencyKey = Annotated[
    Annotated[str, AfterValidator(_printable)] | None,
    Header(
        alias="Idempotency-Key",
        min_length=1,
        max_length=MAX_KEY_CHARS,
        description=f"1 to {MAX_KEY_CHARS} printable characters: the same key and body "
        "again return the same order (another body: 409)",
    ),
]


def sse(event: str, data: Any, eid: int | None = None) -> str:
    """One server-sent event (strict JSON data, ASCII)."""
    head = f"id: {eid}\n" if eid is not None else ""
    return f"{head}event: {event}\ndata: {json.dumps(jsonable(data))}\n\n"


def customer_routes(shop: Shop) -> APIRouter:
    """The customer's (and the kiosk's) routes of one shop."""
    r = APIRouter(route_class=JsonRoute, responses=ERRORS)

    @r.get("/api/health", tags=["meta"], response_model=Health)
    def health() -> dict[str, Any]:
        """Liveness: the API version and the cell."""
        return {"ok": True, "api": API_VERSION, "cell": shop.cell.name, "speed": shop.speed}

    @r.get("/api/menu", tags=["customer"], response_model=Menu)
    def menu() -> dict[str, Any]:
        """The menu (flavors in order) and the most flavors per order."""
        return {"flavors": list(shop.cell.menu), "max_flavors": MAX_FLAVORS, "cell": shop.cell.name}

    @r.get("/api/wait", tags=["customer"], response_model=Wait)
    def wait(flavors: _FlavorsQuery = []) -> dict[str, Any]:  # noqa: B006
        """The wait for an order of these flavors placed now (nothing is stored)."""
        return shop.quote(flavors)

    @r.post(
        "/api/orders",
        status_code=201,
        tags=["customer"],
        response_model=OrderView,
        response_model_exclude_unset=True,
        responses={
            **NOT_JSON,
            409: {
                "model": ErrorReply,
                "description": "the Idempotency-Key names an order with another body",
            },
        },
    )
    async def post_order(
        order: OrderIn, response: Response, key: IdempotencyKey = None
    ) -> dict[str, Any]:
        """Place an order: committed before the 201; a replayed Idempotency-Key returns the
        same order (header ``Idempotent-Replayed: true``; same key, other body: 409). Answers
        the order with its queue position and the estimated ready time from the planner's
        cycle times."""
        view, created = await run_in_threadpool(shop.submit, order, key)
        if not created:
            response.headers["Idempotent-Replayed"] = "true"
        return view

    @r.get(
        "/api/orders/{order_id}",
        tags=["customer"],
        response_model=OrderView,
        response_model_exclude_unset=True,
        responses=NOT_FOUND,
    )
    def get_order(order_id: OrderId) -> dict[str, Any]:
        """One order: status, step, position and estimate."""
        return shop.view(order_or_404(shop.store.get, order_id))

    @r.get(
        "/api/orders/{order_id}/events",
        tags=["customer"],
        response_class=StreamingResponse,
        responses={
            **NOT_FOUND,
            200: {
                "content": {"text/event-stream": {}},
                "description": "``status`` events: each an order (OrderView)",
            },
        },
    )
    async def order_events(order_id: OrderId) -> StreamingResponse:
        """Server-sent events ``status`` for one order until it is collected or ends.

        Each frame is the order's state when it changed (frames coalesce: a step shorter
        than the stream's wake-up may not get its own frame; the event log has every one).
        """
        await run_in_threadpool(order_or_404, shop.store.get, order_id)

        async def gen() -> AsyncIterator[str]:
            ev = shop.hub.subscribe()
            last: Any = None
            try:
                while True:
                    ev.clear()
                    o = await run_in_threadpool(order_or_404, shop.store.get, order_id)
                    v = await run_in_threadpool(shop.view, o)
                    now = (v["status"], v["step"], v.get("position"))
                    if now != last:
                        last = now
                        yield sse("status", v)
                    if v["status"] in TERMINAL:
                        return
                    try:
                        await asyncio.wait_for(ev.wait(), KEEPALIVE_S)
                    except TimeoutError:
                        yield ": keep-alive\n\n"
            finally:
                shop.hub.unsubscribe(ev)

        return StreamingResponse(
            gen(), media_type="text/event-stream", headers={"Cache-Control": "no-store"}
        )

    return r
