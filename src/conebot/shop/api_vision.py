"""The vision system's endpoint: a frame of tracked people, at the cell's sensor rate."""

from __future__ import annotations

import time
from typing import Any

from fastapi import APIRouter

from conebot.shop.models import PeopleFrameIn
from conebot.shop.routing import ERRORS, NOT_JSON, JsonRoute
from conebot.shop.service import Shop
from conebot.shop.views import PeopleAck


def vision_routes(shop: Shop) -> APIRouter:
    """The people feed's route of one shop."""
    r = APIRouter(route_class=JsonRoute, responses=ERRORS)
    age = shop.cell.ssm.stale_after_s

    @r.post(
        "/api/people",
        tags=["vision"],
        response_model=PeopleAck,
        responses=NOT_JSON,
        description=f"""A frame of tracked people (id, position [m], radius [m], timestamp
[Unix s]), one per sensor period (this cell: `[ssm] sensor_period_s` =
{shop.cell.ssm.sensor_period_s:g} s). A frame older than {age:g} s (`sensor_period_s ×
stale_periods`) is refused (422) and kept out; when no newer frame comes for that long, the
arm brakes to a stop (`binding`: "stale people data").""",
    )
    def post_people(frame: PeopleFrameIn) -> dict[str, Any]:
        """A frame of tracked people; see the route's description."""
        f = shop.feed.post(frame, time.time())
        return {"accepted": len(f.names), "t": f.t}

    return r
