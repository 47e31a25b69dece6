"""What the shop API answers, as Pydantic models (the response schemas of ``/openapi.json``).

The service builds plain dicts (:meth:`Shop.view <conebot.shop.service.Shop.view>`,
:meth:`Executor.snapshot <conebot.shop.executor.Executor.snapshot>`); FastAPI checks each
answer against its model here and writes it as strict JSON (a NaN or infinite float is
``null``). Fields that only some answers carry (an order's position and estimate while it
waits, the arm's tick while it runs) are optional and left out when absent. Every error has one
shape, :class:`ErrorReply`.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class _View(BaseModel):
    # fields a newer service adds pass through (each answer is the service's own data)
    model_config = ConfigDict(extra="allow")


class ErrorReply(_View):
    """Every 4xx and 5xx answer: one line, and the value as typed fields."""

    error: str = Field(description="one line: the field, the value as posted and what is allowed")
    field: str = Field(
        description='the field, parameter or header ("flavors[0]", "after", '
        '"Idempotency-Key", "body"), or ""'
    )
    value: Any = Field(
        default=None, description="the value as posted (a long one: its start and …), or null"
    )
    allowed: str = Field(description='what would have been allowed, or ""')


class Health(_View):
    """``GET /api/health``."""

    ok: bool
    api: str = Field(description="the API version")
    cell: str
    speed: float = Field(description="cycle seconds per wall second")


class Menu(_View):
    """``GET /api/menu``."""

    flavors: list[str] = Field(description="the flavors, in menu order")
    max_flavors: int = Field(description="most flavors per order")
    cell: str


class Wait(_View):
    """``GET /api/wait``: the wait for an order placed now."""

    flavors: list[str]
    queue_length: int = Field(description="orders queued ahead")
    estimated_ready_s: float = Field(description="[s] of wall time")
    estimate_basis: str = Field(description='"planned", "similar" or "cycle limit"')
    sensing_cost_s: float | None = Field(
        default=None,
        description="what the people sensor's range adds to this order's cycle [s] (its "
        "plan's moves slowed until the tracker sees far enough); null until it is planned",
    )


class OrderView(_View):
    """One order (see :class:`conebot.shop.orders.Order`); while it waits, its queue
    position and estimate."""

    id: int
    flavors: list[str] = Field(description="bottom first, lower case")
    name: str = Field(description="as typed; shown escaped, never as markup")
    status: str = Field(
        description="queued, preparing, ready, collected, cancelled, failed or interrupted"
    )
    step: str = Field(description='while preparing: "cone", "flavor 2: mango", …')
    reason: str = Field(description="why it was cancelled, failed or interrupted")
    created_at: float = Field(description="Unix time [s]")
    started_at: float | None
    ready_at: float | None
    finished_at: float | None
    cycle_s: float | None = Field(description="the planned cycle [s]")
    delay_s: float | None = Field(description="what the safety monitor and pauses added [s]")
    ssm_stops: int
    position: int | None = Field(default=None, description="orders ahead (while waiting)")
    estimated_ready_s: float | None = Field(default=None, description="[s] from now")
    estimated_ready_at: float | None = Field(default=None, description="Unix time [s]")
    estimate_basis: str | None = Field(
        default=None, description='"planned", "similar" or "cycle limit"'
    )


class PeopleAck(_View):
    """``POST /api/people``: the frame was kept."""

    accepted: int = Field(description="people in the frame")
    t: float = Field(description="the frame's time: its oldest timestamp (Unix time [s])")


class Paused(_View):
    """Pause and resume."""

    paused: bool


class Stopped(_View):
    """Controlled stop: which order it failed."""

    paused: bool
    stopped: int | None = Field(description="the order in progress (now failed), or null")


class Estopped(_View):
    """Emergency stop: which order it failed."""

    paused: bool
    estopped: int | None = Field(description="the order in progress (now failed), or null")


class Summary(_View):
    """Mean, least and most of some times [s] (null with none)."""

    mean: float | None
    min: float | None
    max: float | None


class Stats(_View):
    """Today's numbers (since 00:00 UTC)."""

    orders: int
    served: int
    by_status: dict[str, int]
    orders_per_hour: float
    planned_cycle_s: Summary
    wall_to_ready_s: Summary
    ssm_delay_s: float
    ssm_stops: int
    people_frames: int
    speed: float
    paused: bool


class PersonView(_View):
    """A person the feed reports: a sphere [m]."""

    name: str
    center: list[float]
    radius: float


class ArmView(_View):
    """The arm as measured and as commanded (see :meth:`Executor.snapshot
    <conebot.shop.executor.Executor.snapshot>`); while it runs an order, its tick."""

    state: str = Field(description="idle, planning, running, holding, recovering, fault, …")
    why: str
    paused: bool
    driver: str
    order_id: int | None
    cycle_s: float | None
    q_rad: list[float] | None = Field(description="measured joint angles [rad]")
    q_cmd_rad: list[float] | None = Field(description="commanded joint angles [rad]")
    points_m: list[list[float]] | None = Field(description="joint origins and the TCP [m]")
    faults: list[str]
    recovery_error: str
    sigma: float | None = Field(default=None, description="plan time reached [s]")
    rate: float | None = Field(default=None, description="dσ/dt in [0, 1]")
    t_s: float | None = None
    binding: str | None = Field(
        default=None, description='who sets the rate ("stale people data" when the feed is late)'
    )
    separation_m: float | None = None
    stops: int | None = None
    points_cmd_m: list[list[float]] | None = Field(
        default=None, description="the commanded arm's points [m]"
    )
    people: list[PersonView] = Field(
        default_factory=list, description="as the people feed's newest frame has them"
    )
    path_m: list[list[float]] = Field(
        default_factory=list, description="the current order's planned TCP path [m]"
    )


class Event(_View):
    """One line of the event log; its other fields depend on its kind."""

    id: int
    t: float = Field(description="Unix time [s]")
    order_id: int | None
    kind: str = Field(description="status, arm, ssm, operator, system, …")


class OperatorState(_View):
    """``GET /api/operator/state`` (and each frame of ``/api/operator/stream``)."""

    queue: list[OrderView] = Field(description="queued, preparing, ready and interrupted")
    arm: ArmView
    events: list[Event] = Field(description="log lines after ``after``, oldest first")
    stats: Stats


class Board(_View):
    """``GET /api/board``: what a customer page may know of the shop (numbers, no names)."""

    shop: str = Field(description="open, paused or stopped")
    ready: list[int] = Field(description="order numbers ready to collect, oldest first")
    preparing: list[int] = Field(description="order numbers being made")
    queued: int = Field(description="orders waiting")


class BoxView(_View):
    """A box fixture: center and half extents [m], its axes as the rotation's columns."""

    name: str
    center: list[float]
    half: list[float]
    rotation: list[list[float]]


class StationView(_View):
    """A station's first option as a TCP position [m] (the 3-D view's labels)."""

    name: str
    tcp_m: list[float]


class CellScene(_View):
    """``GET /api/operator/cell``: the cell's static scene for the operator's 3-D view."""

    boxes: list[BoxView]
    floor_z_m: float | None = Field(description="the floor's height [m] (null: no floor)")
    link_radius_m: list[float]
    cone_radius_m: float
    stations: list[StationView]


class Replay(_View):
    """``GET /api/operator/replay/{id}``: a past order, its plan sampled and its timing."""

    order: OrderView
    events: list[Event] = Field(description="its log, oldest first")
    plan_t_s: list[float] = Field(description="plan time of each frame [s]")
    points_m: list[list[list[float]]] = Field(description="the arm per frame, (N, 6, 3) [m]")
    path_m: list[list[float]] = Field(description="the TCP path, (M, 3) [m]")
    timing: list[list[float]] = Field(description="(cycle time, plan time σ) knots [s]")
    cycle_s: float | None
    stored_cycle_s: float | None = None


class Hour(_View):
    """One UTC hour of today."""

    hour: int
    served: int
    cycle_s: float | None = Field(description="mean planned cycle of those served [s]")
    ssm_delay_s: float = Field(description="their added delay, summed [s]")


class Hourly(_View):
    """``GET /api/operator/hourly``: today hour by hour, midnight (UTC) to now."""

    hours: list[Hour]


class Events(_View):
    """``GET /api/operator/events``: log lines of one order and/or one kind."""

    events: list[Event]
