"""The operator's endpoints (``Authorization: Bearer TOKEN``): pause, stop, emergency stop,
cancel, collected, state, stats, the live stream."""

from __future__ import annotations

import asyncio
import hmac
import math
import time
from collections.abc import AsyncIterator, Callable
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query
from fastapi.responses import FileResponse, Response, StreamingResponse
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.concurrency import run_in_threadpool

from conebot.errors import InputError
from conebot.shop.api_customer import KEEPALIVE_S, sse
from conebot.shop.routing import (
    ERRORS,
    NOT_FOUND,
    OPERATOR,
    EventId,
    JsonRoute,
    OrderId,
    UnauthorizedError,
    error_reply,
    order_or_404,
)
from conebot.shop.service import Shop
from conebot.shop.views import Estopped, OperatorState, OrderView, Paused, Stats, Stopped

OPERATOR_FRAME_S = 0.25
"""The operator stream sends the arm's state at least this often while it works [s]."""
STATE_REUSE_S = 0.05
"""The queue, arm and stats of ``/api/operator/state`` are made at most this often and shared
by every request meanwhile, unless the event log grew [s]: the HTTP server runs in the process
of the arm's control loop, and requests in a tight loop took the interpreter from it long
enough to miss a Dynamixel cycle (the log lines are always fresh)."""
EVENTS_SHOWN = 100
"""A new viewer (``after=0``) gets this many of the newest log lines."""

_bearer = HTTPBearer(auto_error=False, description="the operator token the shop printed")


def operator_auth(token: str) -> Callable[..., None]:
    """The dependency every operator route has: ``Authorization: Bearer token`` (compared in
    constant time), else :class:`~conebot.shop.routing.UnauthorizedError` (401)."""
    secret = token.encode()

    def operator(creds: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]) -> None:
        given = b"" if creds is None else creds.credentials.encode("utf-8", "backslashreplace")
        if creds is None or not hmac.compare_digest(given, secret):
            raise UnauthorizedError

    return operator


def operator_routes(
    shop: Shop, token: str, arm: Callable[[], dict[str, Any]] | None = None
) -> APIRouter:
    """The operator's routes of one shop; each needs ``token`` (compared in constant time).
    ``arm`` gives the state's ``arm`` (default: the executor's snapshot)."""
    arm_now = shop.executor.snapshot if arm is None else arm
    operator = operator_auth(token)

    r = APIRouter(
        route_class=JsonRoute,
        responses={**ERRORS, **OPERATOR},
        dependencies=[Depends(operator)],
        tags=["operator"],
    )

    @r.post("/api/operator/pause", response_model=Paused)
    def pause() -> dict[str, Any]:
        """Brake the arm to a stop along its path and hold the queue."""
        shop.executor.set_paused(True)
        return {"paused": True}

    @r.post("/api/operator/resume", response_model=Paused)
    def resume() -> dict[str, Any]:
        """Resume the arm and the queue (after a stop, a fault or an emergency stop: first the
        recovery move from where the arm is)."""
        shop.executor.set_paused(False)
        return {"paused": False}

    @r.post("/api/operator/stop", response_model=Stopped)
    def stop() -> dict[str, Any]:
        """Controlled stop (IEC 60204-1 category 2): the arm brakes along its path and holds;
        the order in progress fails ("stopped by the operator"); the queue is paused. Resume
        runs a verified recovery move home from where the arm is, then the queue."""
        return {"paused": True, "stopped": shop.executor.stop()}

    @r.post("/api/operator/estop", response_model=Estopped)
    def estop(
        release: Annotated[
            bool, Query(description="true or false (true: cut the torque, category 0)")
        ] = False,
    ) -> dict[str, Any]:
        """Emergency stop: the arm holds where it is at once (category 1; ``release=true``
        cuts the torque: category 0); the order fails; resume runs the recovery move."""
        return {"paused": True, "estopped": shop.executor.estop(release)}

    @r.post(
        "/api/orders/{order_id}/cancel",
        response_model=OrderView,
        response_model_exclude_unset=True,
        responses=NOT_FOUND,
    )
    def cancel(order_id: OrderId) -> dict[str, Any]:
        """Cancel a queued order, or the one being prepared (its cycle ends now)."""
        o = order_or_404(shop.store.get, order_id)
        if not shop.store.transition(
            o.id,
            ("queued", "preparing"),
            "cancelled",
            time.time(),
            reason="cancelled by the operator",
            finished_at=time.time(),
        ):
            raise InputError.invalid("status", o.status, "queued or preparing", f"order {o.id}")
        shop.executor.abort(o.id, "cancelled", "cancelled by the operator")
        shop.hub.notify()
        return shop.view(order_or_404(shop.store.get, order_id))

    @r.post(
        "/api/orders/{order_id}/collected",
        response_model=OrderView,
        response_model_exclude_unset=True,
        responses=NOT_FOUND,
    )
    def collected(order_id: OrderId) -> dict[str, Any]:
        """Mark a ready order collected."""
        o = order_or_404(shop.store.get, order_id)
        if not shop.store.transition(
            o.id, ("ready",), "collected", time.time(), finished_at=time.time()
        ):
            raise InputError.invalid("status", o.status, "ready", f"order {o.id}")
        shop.hub.notify()
        return shop.view(order_or_404(shop.store.get, order_id))

    @r.get(
        "/api/orders/{order_id}/recording",
        response_class=FileResponse,
        responses={
            **NOT_FOUND,
            200: {"content": {"application/octet-stream": {}}, "description": "the MCAP file"},
        },
    )
    def recording(order_id: OrderId) -> Response:
        """The order's flight recording (MCAP: joint states, set points, TF, markers, events;
        opens in Foxglove, PlotJuggler, rosbags; ``conebot replay``), once its run ended."""
        o = order_or_404(shop.store.get, order_id)
        if not shop.recordings.has(o.id):
            return error_reply(
                404,
                f"order {o.id} has no recording (not run yet, running, or "
                f"older than the newest {shop.recordings.keep} kept)",
                "order_id",
                order_id,
                "an order whose run has ended",
            )
        path = shop.recordings.path(o.id)
        return FileResponse(path, media_type="application/octet-stream", filename=path.name)

    @r.get("/api/operator/stats", response_model=Stats)
    def stats() -> dict[str, Any]:
        """Today's stats: served, orders/hour, cycle times, SSM delays and stops."""
        return shop.stats()

    @r.get("/api/operator/state", response_model=OperatorState, response_model_exclude_unset=True)
    def state(after: EventId = 0) -> dict[str, Any]:
        """The queue, the arm, and the event log after event id ``after``."""
        return _state(after)

    made: list[Any] = [-math.inf, -1, None]  # when the shared part was made, the log's end, it

    def _state(after: int) -> dict[str, Any]:
        last = shop.store.last_event_id()
        if after <= 0:  # a new viewer: the last lines of the log
            after = max(0, last - EVENTS_SHOWN)
        now = time.monotonic()
        if now - made[0] >= STATE_REUSE_S or last != made[1]:  # a change logged: made anew
            active = shop.store.orders(("queued", "preparing", "ready", "interrupted"), limit=200)
            made[:] = (
                now,
                last,
                {"queue": [shop.view(o) for o in active], "arm": arm_now(), "stats": shop.stats()},
            )
        return {**made[2], "events": shop.store.events(after, limit=200)}

    @r.get(
        "/api/operator/stream",
        response_class=StreamingResponse,
        responses={
            200: {
                "content": {"text/event-stream": {}},
                "description": "``state`` events: each an OperatorState, its id the last event's",
            }
        },
    )
    async def operator_stream(after: EventId = 0) -> StreamingResponse:
        """Server-sent events ``state`` (queue, arm, new log lines) on every change."""

        async def gen() -> AsyncIterator[str]:
            ev, last = shop.hub.subscribe(), after
            try:
                while True:
                    ev.clear()
                    s = await run_in_threadpool(_state, last)
                    if s["events"]:
                        last = s["events"][-1]["id"]
                    yield sse("state", s, last)
                    try:
                        await asyncio.wait_for(
                            ev.wait(), OPERATOR_FRAME_S if s["arm"]["order_id"] else KEEPALIVE_S
                        )
                    except TimeoutError:
                        pass
                    await asyncio.sleep(0.05)  # at most ~20 frames a second
            finally:
                shop.hub.unsubscribe(ev)

        return StreamingResponse(
            gen(), media_type="text/event-stream", headers={"Cache-Control": "no-store"}
        )

    return r
