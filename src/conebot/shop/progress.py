"""An order's progress while the arm makes it: the step the customer sees, when it is ready,
and the SSM stops it met — from the plan time the control loop reached each cycle."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from typing import Any

from conebot.robot.loop import LoopTick
from conebot.shop.orders import Order, Store, step_name, stop_labels
from conebot.trajectory.plan import Plan


class OrderProgress:
    """Follows one order's cycle tick by tick and stores each change of step and the ready.

    The order is ready once the arm rests at the customer (the hand-over dwell) or is past it.

    Args:
        store: The orders.
        order: The order being made.
        plan: Its plan.
        notify: Called after every change stored.
        on_step: Called with ("step", {"t_s", "step"}) at each new step and ("ready",
            {"t_s"}) at the ready, at the cycle's time [s] (a flight recorder's events).
    """

    def __init__(
        self,
        store: Store,
        order: Order,
        plan: Plan,
        notify: Callable[[], None],
        on_step: Callable[[str, Mapping[str, Any]], None] = lambda k, f: None,
    ) -> None:
        self.store, self.order, self.plan, self.notify = store, order, plan, notify
        self.on_step = on_step
        self.labels = stop_labels(plan)
        self.shown, self.status, self.stops = "", "preparing", 0
        self.tick: dict[str, Any] = {}
        """What the arm is doing, for the shop's snapshot: σ, rate, the binding person, the
        separation from them and their S_p (``protective_m``) [m]."""

    def _ready(self, delay_s: float | None) -> None:
        self.status = "ready"
        extra = {} if delay_s is None else {"delay_s": delay_s}
        self.store.transition(
            self.order.id,
            ("preparing",),
            "ready",
            time.time(),
            step="",
            ready_at=time.time(),
            cycle_s=self.plan.cycle_time_s,
            ssm_stops=self.stops,
            **extra,
        )
        self.notify()

    def counting(
        self, f: Callable[[str, dict[str, Any]], None]
    ) -> Callable[[str, dict[str, Any]], None]:
        """The loop's ``on_event``: an SSM stop is counted, then ``f``. (Counted from the events,
        not the ticks: the monitor steps several times a control cycle and a cycle's tick
        carries its last step only — a stop in an earlier one went uncounted.)"""

        def event(kind: str, fields: dict[str, Any]) -> None:
            self.stops += kind == "ssm" and fields.get("event") == "stop"
            f(kind, fields)

        return event

    def on_tick(self, t: LoopTick) -> None:
        """One control cycle: store a new step or the ready."""
        tk, plan = t.ssm, self.plan
        self.tick = {
            "sigma": t.sigma,
            "rate": t.rate,
            "t_s": t.t_s,
            "binding": tk.binding if tk is not None else t.why,
            "separation_m": None
            if tk is None or not math.isfinite(tk.separation_m)
            else tk.separation_m,
            "stops": self.stops,
            "protective_m": None
            if tk is None or not math.isfinite(tk.protective_m)
            else tk.protective_m,
        }
        if self.status != "preparing":
            return
        seg = int(plan.segment_index(min(t.sigma, plan.cycle_time_s)))
        stop, n = self.labels[seg], len(self.order.flavors)
        if stop >= n + 3 or (stop == n + 2 and plan.segments[seg].kind == "dwell"):
            self._ready(max(0.0, t.t_s - t.sigma))
            self.on_step("ready", {"t_s": t.t_s})
        elif step_name(self.order.flavors, stop) != self.shown:
            self.shown = step_name(self.order.flavors, stop)
            self.on_step("step", {"t_s": t.t_s, "step": self.shown})
            self.store.transition(
                self.order.id,
                ("preparing",),
                "preparing",
                time.time(),
                step=self.shown,
                cycle_s=plan.cycle_time_s,
            )
            self.notify()

    def done(self) -> None:
        """The cycle completed: ready, if no tick said so already."""
        if self.status == "preparing":
            self._ready(None)


def log_loop_event(store: Store, order_id: int | None, kind: str, f: Mapping[str, Any]) -> None:
    """Log one of the control loop's events (``ControlLoop.on_event``) in the store: an SSM
    slow-down or stop in the ``ssm`` log, anything else in the ``arm`` log."""
    if kind == "ssm":
        sep = f["separation_m"]
        store.log(
            "ssm",
            time.time(),
            order_id,
            event=f["event"],
            cycle_t_s=f["t_s"],
            plan_time_s=f["plan_time_s"],
            separation_m=sep if math.isfinite(sep) else None,
            protective_m=f["protective_m"],
            who=f["who"],
        )
    else:
        store.log(
            "arm", time.time(), order_id, event=kind, **{k: v for k, v in f.items() if k != "t_s"}
        )
