"""The routes behind the pages' views, registered on the shop's app by :func:`register`:

- ``GET /api/board`` (customer): the shop open, paused or stopped and the pickup board;
- ``GET /api/operator/cell``: the cell's fixtures for the operator's 3-D view;
- ``GET /api/operator/replay/{order_id}``: a past order's event log and its plan, sampled;
- ``GET /api/operator/hourly``: today's orders/hour, cycle time and SSM delay per hour;
- ``GET /api/operator/events``: the event log of one order and/or of one kind;
- ``GET /static/vendor/{name}``: the vendored three.js (the operator page works offline).

Kept apart from :mod:`conebot.shop.api` so the views grow without growing the API module.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

from fastapi import FastAPI
from fastapi.params import Depends
from fastapi.responses import JSONResponse, Response

from conebot.shop.board import board
from conebot.shop.hourly import hourly
from conebot.shop.scene import SceneView, fixtures, replay
from conebot.shop.service import Shop
from conebot.shop.web import jsonable

VENDOR = {"three.module.js": "text/javascript", "three.core.js": "text/javascript"}
"""The vendored files served under ``/static/vendor/`` (their licenses sit beside them)."""
EVENTS_LIMIT = 1000
"""Most events one ``GET /api/operator/events`` returns."""


def _missing(field: str, value: Any, message: str, allowed: str) -> JSONResponse:
    return JSONResponse({"error": message, "field": field, "value": value, "allowed": allowed},
                        status_code=404)  # fmt: skip


def register(app: FastAPI, shop: Shop, op: list[Depends]) -> SceneView:
    """Add the view routes to ``app``; ``op`` is the operator dependency (bearer token).

    Returns:
        The live scene, whose :meth:`SceneView.arm` the operator stream sends as ``arm``.
    """
    scene = SceneView(shop)

    @app.get("/api/board", tags=["customer"])
    def pickup_board() -> dict[str, Any]:
        """The shop (open, paused, stopped) and the order numbers being made and ready."""
        return board(shop)

    @app.get("/api/operator/cell", tags=["operator"], dependencies=op)
    def cell_scene() -> dict[str, Any]:
        """The cell's fixtures for the 3-D view: boxes, floor, link and cone radii [m]."""
        return fixtures(shop.cell)

    @app.get("/api/operator/replay/{order_id}", tags=["operator"], dependencies=op,
             response_model=None)  # fmt: skip
    def order_replay(order_id: int) -> Any:
        """A past order replayed: its events, its plan's arm points over cycle time and the
        plan time σ against cycle time from its SSM events."""
        o = shop.store.get(order_id)
        if o is None:
            return _missing("order_id", order_id, f"order_id = {order_id} is not an order",
                            "an existing order id")  # fmt: skip
        return jsonable(replay(shop, o))

    @app.get("/api/operator/hourly", tags=["operator"], dependencies=op)
    def hourly_stats() -> Any:
        """Today's hours (UTC): orders served, mean planned cycle [s], SSM delay [s]."""
        return jsonable(hourly(shop.store))

    @app.get("/api/operator/events", tags=["operator"], dependencies=op)
    def events(order_id: int | None = None, kind: str = "", after: int = 0) -> Any:
        """Events after id ``after`` (oldest first, at most :data:`EVENTS_LIMIT`), of one order
        and/or one kind (``status``, ``ssm``, ``arm``, ``operator``, ``system``)."""
        evs = shop.store.events(after, order_id=order_id, limit=EVENTS_LIMIT)
        return jsonable({"events": [e for e in evs if not kind or e["kind"] == kind]})

    @app.get("/static/vendor/{name}", include_in_schema=False)
    def vendor(name: str) -> Response:
        if name not in VENDOR:
            return _missing("name", name, f"no vendored file {name!r}", ", ".join(VENDOR))
        text = resources.files("conebot.shop").joinpath("static", "vendor", name).read_text(
            "utf-8")
        return Response(text, media_type=VENDOR[name], headers={"Cache-Control": "max-age=3600"})

    return scene
