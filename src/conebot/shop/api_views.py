"""The routes behind the pages' views (beside the API of :mod:`conebot.shop.api_customer` and
:mod:`conebot.shop.api_operator`, with the same models, refusals and id checks):

- ``GET /api/board`` (customer): the shop open, paused or stopped and the pickup board;
- ``GET /api/operator/cell``: the cell's fixtures for the operator's 3-D view;
- ``GET /api/operator/replay/{order_id}``: a past order's event log and its plan, sampled;
- ``GET /api/operator/hourly``: today's orders/hour, cycle time and SSM delay per hour;
- ``GET /api/operator/events``: the event log of one order and/or of one kind;
- ``GET /static/vendor/{name}``: the vendored three.js (the operator page works offline).
"""

from __future__ import annotations

from importlib import resources
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, FastAPI, Query
from fastapi.responses import Response

from conebot.shop.api_operator import operator_auth
from conebot.shop.board import board
from conebot.shop.hourly import hourly
from conebot.shop.routing import (
    ERRORS,
    NOT_FOUND,
    OPERATOR,
    EventId,
    JsonRoute,
    OptionalOrderId,
    OrderId,
    error_reply,
    order_or_404,
)
from conebot.shop.scene import SceneView, fixtures, replay
from conebot.shop.service import Shop
from conebot.shop.views import Board, CellScene, Events, Hourly, Replay
from conebot.shop.web import jsonable

VENDOR = {"three.module.js": "text/javascript", "three.core.js": "text/javascript"}
"""The vendored files served under ``/static/vendor/`` (their licenses sit beside them)."""
EVENTS_LIMIT = 1000
"""Most events one ``GET /api/operator/events`` returns."""


def view_routes(app: FastAPI, shop: Shop, token: str) -> SceneView:
    """Add the view routes to ``app`` (the operator's need ``token``).

    Returns:
        The live scene, whose :meth:`SceneView.arm` the operator's state sends as ``arm``.
    """
    scene = SceneView(shop)
    customer = APIRouter(route_class=JsonRoute, responses=ERRORS, tags=["customer"])
    op = APIRouter(
        route_class=JsonRoute,
        responses={**ERRORS, **OPERATOR},
        tags=["operator"],
        dependencies=[Depends(operator_auth(token))],
    )

    @customer.get("/api/board", response_model=Board)
    def pickup_board() -> dict[str, Any]:
        """The shop (open, paused, stopped) and the order numbers being made and ready."""
        return board(shop)

    @op.get("/api/operator/cell", response_model=CellScene)
    def cell_scene() -> dict[str, Any]:
        """The cell's fixtures for the 3-D view: boxes, floor, link and cone radii [m]."""
        return fixtures(shop.cell)

    @op.get("/api/operator/replay/{order_id}", response_model=Replay, responses=NOT_FOUND)
    def order_replay(order_id: OrderId) -> Any:
        """A past order replayed: its events, its plan's arm points over cycle time and the
        plan time σ against cycle time from its SSM events."""
        return jsonable(replay(shop, order_or_404(shop.store.get, order_id)))

    @op.get("/api/operator/hourly", response_model=Hourly)
    def hourly_stats() -> Any:
        """Today's hours (UTC): orders served, mean planned cycle [s], SSM delay [s]."""
        return jsonable(hourly(shop.store))

    @op.get("/api/operator/events", response_model=Events)
    def events(
        order_id: OptionalOrderId = None,
        kind: Annotated[
            Literal["", "status", "ssm", "arm", "operator", "system"],
            Query(description="one kind, or all"),
        ] = "",
        after: EventId = 0,
    ) -> Any:
        """Events after id ``after`` (oldest first, at most :data:`EVENTS_LIMIT`), of one order
        and/or one kind (``status``, ``ssm``, ``arm``, ``operator``, ``system``)."""
        evs = shop.store.events(after, order_id=order_id, limit=EVENTS_LIMIT)
        return jsonable({"events": [e for e in evs if not kind or e["kind"] == kind]})

    app.include_router(customer)
    app.include_router(op)

    @app.get("/static/vendor/{name}", include_in_schema=False)
    def vendor(name: str) -> Response:
        if name not in VENDOR:
            return error_reply(404, f"no vendored file {name!r}", "name", name, ", ".join(VENDOR))
        text = resources.files("conebot.shop").joinpath("static", "vendor", name).read_text("utf-8")
        return Response(text, media_type=VENDOR[name], headers={"Cache-Control": "max-age=3600"})

    return scene
