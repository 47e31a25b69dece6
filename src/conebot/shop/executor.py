"""The robot executor: one order at a time, in queue order, on a clock, watched by the SSM.

For each order the executor plans and verifies the cycle with the library
(:func:`conebot.planning.plan_order`; plans are cached per order, cycle times persisted),
then runs it on a clock: every ``ssm.tick_s`` of cycle time one :meth:`SsmMonitor.step` with
the newest people frame — the same rule as the offline :func:`~conebot.safety.ssm.monitor_plan`
— and ``speed`` cycle seconds pass per wall second (a demo faster than real time; people are
then relatively slower, which only makes the monitor more careful). Between frames each
person's radius grows by how far they may have walked since they were seen. Stale people data
and an operator's pause both brake the arm to a stop along its path; ``stop`` aborts the cycle
at once. Every step, slow-down, stop and resume is logged in the store with its time.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConebotError, InfeasibleError
from conebot.model.kinematics import joint_origins, tcp_position
from conebot.planning.cell import Cell
from conebot.planning.plan import Plan
from conebot.safety.ssm import STALE, SsmMonitor
from conebot.shop.people import Frame, PeopleFeed
from conebot.shop.planner import Planner
from conebot.shop.store import Order, Store

WAKE_S = 0.01
"""Longest the executor sleeps between batches of ticks [s] (wall time)."""
IDLE_S = 0.2
"""Longest it waits for a new order or a resume before looking again [s]."""
MAX_TICKS_PER_WAKE = 2000
"""Ticks run in one batch at most (a slow machine falls behind rather than stalling)."""
PAUSED = "paused by the operator"


def stop_labels(plan: Plan) -> list[int]:
    """For each segment, the index of the route stop it serves (1 cone, 2.. flavors, …).

    A move serves the stop it heads for (a via move the next station), a dwell the stop it
    rests at: route = home, cone, flavor 1..n, customer, home.
    """
    stop, out = 0, []
    for seg in plan.segments:
        if seg.kind == "move":
            out.append(stop + 1)
            stop += seg.target != "via"
        else:
            out.append(stop)
    return out


def step_name(order: tuple[str, ...], stop: int) -> str:
    """What the order is at while the arm serves route stop ``stop``."""
    n = len(order)
    if stop <= 1:
        return "cone"
    if stop <= n + 1:
        return f"flavor {stop - 1}: {order[stop - 2]}"
    return "handing over" if stop == n + 2 else "returning home"


class Executor:
    """The robot: a thread that serves the queue (see the module docstring).

    Args:
        store: The orders.
        cell: The cell.
        feed: The live people feed.
        planner: Plans and cycle times.
        speed: Cycle seconds per wall second (> 0).
        notify: Called (from the executor's thread) after every change it stores.
    """

    def __init__(self, store: Store, cell: Cell, feed: PeopleFeed, planner: Planner, *,
                 speed: float = 1.0,
                 notify: Callable[[], None] = lambda: None) -> None:  # fmt: skip
        self.store, self.cell, self.feed, self.planner = store, cell, feed, planner
        self.speed, self.notify = speed, notify
        self.paused = store.setting("paused", "0") == "1"
        self._wake = threading.Condition()
        self._quit = False
        self._abort: tuple[int, str, str] | None = None  # (order, status, reason)
        self._thread: threading.Thread | None = None
        self.current: Order | None = None
        self._plan: Plan | None = None
        self._tick: dict[str, Any] = {}

    def start(self) -> None:
        """Start serving in a daemon thread."""
        self._thread = threading.Thread(target=self._run, name="conebot-executor", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the thread (the order in progress stays ``preparing``: a restart marks it)."""
        with self._wake:
            self._quit = True
            self._wake.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    def wake(self) -> None:
        """A new order or a resume: look at the queue now."""
        with self._wake:
            self._wake.notify_all()

    def set_paused(self, paused: bool) -> None:
        """Pause (the arm brakes to a stop along its path and holds) or resume."""
        self.paused = paused
        self.store.put_setting("paused", "1" if paused else "0", time.time())
        self.wake()
        self.notify()

    def abort(self, order_id: int, status: str, reason: str) -> None:
        """End the order in progress now (``cancelled`` or ``failed`` with ``reason``)."""
        self._abort = (order_id, status, reason)
        self.wake()

    def snapshot(self) -> dict[str, Any]:
        """What the arm is doing: order, step, σ, rate, the binding person, joint points."""
        cur, plan, tick = self.current, self._plan, dict(self._tick)
        q = self.cell.stations["home"].q if plan is None else \
            plan.evaluate(np.array([tick.get("sigma", 0.0)]))[0][0]  # fmt: skip
        pts = np.vstack([joint_origins(self.cell.arm, q), tcp_position(self.cell.arm, q)])
        return {"paused": self.paused, "order_id": None if cur is None else cur.id,
                "cycle_s": None if plan is None else plan.cycle_time_s,
                "q_rad": q.tolist(), "points_m": pts.tolist(), **tick}  # fmt: skip

    def _grown(self, frame: Frame) -> FloatArray:
        """How far each person may have moved since the frame was seen [m], (K,).

        A frame is a snapshot: until the next one, a person seen at p is anywhere within
        v_h·age of p, v_h the larger of the model's near speed and their own measured speed
        (plus ``speed_uncertainty_mps``). Growing the radii by it keeps the monitor's
        guarantee between frames (the rule itself assumes positions that move continuously).
        """
        p = self.cell.ssm
        age = max(0.0, time.time() - frame.t)
        vh = np.maximum(max(p.human_speed_mps, p.human_speed_near_mps),
                        np.asarray(frame.speeds) + p.speed_uncertainty_mps)  # fmt: skip
        out: FloatArray = vh * age
        return out

    def _run(self) -> None:
        while not self._quit:
            order = None if self.paused else self.store.next_queued()
            if order is None:
                with self._wake:
                    self._wake.wait(IDLE_S)
                continue
            try:
                self._serve(order)
            except Exception as exc:  # a bug must not stop the shop: that order fails, logged
                self.store.transition(order.id, ("preparing", "ready"), "failed", time.time(),
                                      reason=f"executor error: {type(exc).__name__}: {exc}",
                                      finished_at=time.time())  # fmt: skip
            finally:
                self.current, self._plan, self._tick = None, None, {}
                self.notify()

    def _set(self, order: Order, expect: tuple[str, ...], status: str, **fields: Any) -> bool:
        ok = self.store.transition(order.id, expect, status, time.time(), **fields)
        self.notify()
        return ok

    def _serve(self, order: Order) -> None:
        now = time.time()
        if not self._set(order, ("queued",), "preparing", step="planning", started_at=now):
            return
        self.current = order
        try:
            plan = self.planner.plan(order.flavors)
        except ConebotError as exc:
            self._set(order, ("preparing",), "failed", reason=str(exc), finished_at=time.time())
            return
        self._plan = plan
        labels = stop_labels(plan)
        n = len(order.flavors)
        mon = SsmMonitor(plan, self.cell)
        # the tick kernel is compiled (or loaded from numba's cache) on its first call: on a
        # throw-away monitor, before this cycle's clock starts (else the arm jumps ahead)
        SsmMonitor(plan, self.cell).step(0.0, np.zeros((1, 3)), [1.0], [0.0], [""])
        t_sim, stops, shown = 0.0, 0, ""
        wall_ref, sim_ref = time.monotonic(), 0.0
        burst = 0  # ticks run since the loop last slept (a wake may end at a segment change)
        seg_starts = [s.start_s for s in plan.segments[1:]] + [math.inf]
        status = "preparing"
        while not mon.done and not self._quit:
            if self._abort is not None:
                oid, st, why = self._abort
                self._abort = None
                if oid == order.id:
                    if st == "failed":  # cancelled is set by the API before it calls abort
                        self._set(order, ("preparing",), st, reason=why,  # a served cone stays
                                  finished_at=time.time())  # fmt: skip
                    return
            tick = self.cell.ssm.tick_s
            target = sim_ref + (time.monotonic() - wall_ref) * self.speed
            frame = self.feed.latest()
            why = PAUSED if self.paused else (STALE if self.feed.stale(time.time()) else "")
            args: tuple[Any, ...] = ((), (), (), ())
            if frame is not None and not why:
                args = (frame.centers, frame.radii + self._grown(frame), frame.speeds,
                        frame.names)  # fmt: skip
            k, next_start = 0, seg_starts[int(plan.segment_index(mon.sigma))]
            try:
                while t_sim < target and not mon.done and burst + k < MAX_TICKS_PER_WAKE:
                    tk = mon.step(t_sim, *args, stop=why)
                    t_sim += tick
                    k += 1
                    if tk.event is not None:
                        ev = tk.event
                        stops += ev.kind == "stop"
                        self.store.log("ssm", time.time(), order.id, event=ev.kind,
                                       cycle_t_s=ev.t_s, plan_time_s=ev.plan_time_s,
                                       separation_m=_finite(ev.separation_m),
                                       protective_m=ev.protective_distance_m,
                                       who=ev.obstacle)  # fmt: skip
                        self.notify()
                    if why == PAUSED and tk.new_sigma == tk.sigma:
                        break  # paused and still: the clock stops too
                    if mon.sigma >= next_start:
                        break  # a new segment: its step is logged before the next tick
            except InfeasibleError as exc:
                self._set(order, ("preparing",), "failed", reason=str(exc),
                          finished_at=time.time())  # fmt: skip
                return
            self._tick = {"sigma": mon.sigma, "rate": mon.rate, "t_s": t_sim,
                          "binding": tk.binding if k else why,
                          "separation_m": _finite(tk.separation_m) if k else None,
                          "stops": stops}  # fmt: skip
            seg = int(plan.segment_index(mon.sigma))
            stop = labels[seg]
            is_ready = stop >= n + 3 or (stop == n + 2 and plan.segments[seg].kind == "dwell")
            if status == "preparing" and (is_ready or mon.done):
                status = "ready"
                self._set(order, ("preparing",), "ready", step="", ready_at=time.time(),
                          cycle_s=plan.cycle_time_s, ssm_stops=stops,
                          delay_s=max(0.0, t_sim - mon.sigma))  # fmt: skip
            elif status == "preparing" and step_name(order.flavors, stop) != shown:
                shown = step_name(order.flavors, stop)
                self._set(order, ("preparing",), "preparing", step=shown,
                          cycle_s=plan.cycle_time_s)  # fmt: skip
            if why == PAUSED and k and tk.new_sigma == tk.sigma:
                wall_ref, sim_ref = time.monotonic(), t_sim
                with self._wake:
                    self._wake.wait(IDLE_S)
                wall_ref, burst = time.monotonic(), 0
                continue
            burst += k
            if burst >= MAX_TICKS_PER_WAKE:  # behind: do not try to catch up the backlog
                wall_ref, sim_ref, burst = time.monotonic(), t_sim, 0
            ahead = (t_sim - target) / self.speed
            if ahead > 0:
                burst = 0
            time.sleep(min(WAKE_S, max(0.0, ahead)))
        if status == "ready" and stops:
            self.store.log("ssm", time.time(), order.id, event="cycle", stops=stops,
                           cycle_t_s=t_sim)  # fmt: skip


def _finite(x: float) -> float | None:
    return x if np.isfinite(x) else None
