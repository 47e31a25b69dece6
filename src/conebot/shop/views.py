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

    error: str = Field(description="one line: the field, the value as posted and what is "
                                   "allowed")  # fmt: skip
    field: str = Field(description='the field, parameter or header ("flavors[0]", "after", '
                                   '"Idempotency-Key", "body"), or ""')  # fmt: skip
    value: Any = Field(default=None, description="the value as posted (a long one: its start "
                                                 "and …), or null")  # fmt: skip
    allowed: str = Field(description="what would have been allowed, or \"\"")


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


class OrderView(_View):
    """One order (see :class:`conebot.shop.orders.Order`); while it waits, its queue
    position and estimate."""

    id: int
    flavors: list[str] = Field(description="bottom first, lower case")
    name: str = Field(description="as typed; shown escaped, never as markup")
    status: str = Field(description="queued, preparing, ready, collected, cancelled, failed "
                                    "or interrupted")  # fmt: skip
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
    estimate_basis: str | None = Field(default=None,
                                       description='"planned", "similar" or "cycle limit"')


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
    binding: str | None = Field(default=None, description='who sets the rate ("stale people '
                                                          'data" when the feed is late)')
    separation_m: float | None = None
    stops: int | None = None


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
