"""The robot executor: serves the queue's orders one at a time, and the operator's commands.

It never advances the arm itself: each order's verified plan is streamed to a
:mod:`conebot.robot` driver by a :class:`~conebot.robot.loop.ControlLoop` (read the arm →
tracking and fault checks → the SSM monitor on the measured configuration → write the set
point) of :class:`~conebot.shop.arm.ShopArm`, which it is built on: the states, the loop, the
arm as measured that :meth:`Executor.snapshot` reports, the recovery move.

A recovery runs at once after a cancel or a blocked cycle, when the operator resumes after a
stop, a fault or an emergency stop, and before anything else at start-up if the arm is not at
home. Every order starts from the measured configuration (within ``station_tolerance`` of
the plan's home, else the recovery comes first). Operator commands are consumed between
control cycles; order statuses follow :data:`~conebot.shop.arm.ORDER_STATUS`; every step,
slow-down, stop and fault is logged."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from conebot.errors import ConebotError
from conebot.model.cell import Cell
from conebot.planning.recovery import worst_case_hold
from conebot.robot.clock import Clock
from conebot.robot.driver import Driver, DriverError
from conebot.robot.ideal import PositionFile
from conebot.robot.loop import LoopTick
from conebot.shop.arm import AFTER_RUN, ShopArm
from conebot.shop.people import PeopleFeed
from conebot.shop.planner import Planner
from conebot.shop.progress import OrderProgress
from conebot.shop.recordings import Recordings
from conebot.shop.store import Order, Store

IDLE_S = 0.2
"""Longest the executor waits for a new order or a resume before looking again [s]."""


class Executor(ShopArm):
    """The robot: a thread that serves the queue on a driver (see the module docstring).

    Args:
        store: The orders.
        cell: The cell.
        feed: The live people feed.
        planner: Plans and cycle times.
        driver: The arm (not yet connected: :meth:`start` connects it and reads it first).
        clock: The driver's clock.
        notify: Called (from the executor's thread) after every change it stores.
        memory: Where a simulated arm's measured position is kept across processes.
        recordings: Where each order's run is recorded (None: nowhere).
    """

    def __init__(
        self,
        store: Store,
        cell: Cell,
        feed: PeopleFeed,
        planner: Planner,
        driver: Driver,
        clock: Clock,
        *,
        notify: Callable[[], None] = lambda: None,
        memory: PositionFile | None = None,
        recordings: Recordings | None = None,
    ) -> None:
        super().__init__(store, cell, feed, driver, clock, notify=notify, memory=memory)
        self.planner = planner
        self.recordings = recordings or Recordings(".", keep=0)  # None: nothing is recorded
        self._wake = threading.Condition()
        self._quit = False
        self._cancel: int | None = None
        self._thread: threading.Thread | None = None

    # --- life cycle -------------------------------------------------------------------------
    def connect(self) -> None:
        """Connect the driver and read where the arm is (idempotent); an arm not at home gets
        a recovery move before anything is served.

        Raises:
            DriverError: The arm cannot be reached.
        """
        if self._js is not None:
            return
        self.driver.connect()
        self._js = self.driver.read()
        if not self._at_home(self._js.q):
            self._recover = worst_case_hold(self.cell)
            self.store.log("arm", time.time(), event="not at home", q_rad=self._js.q.tolist())

    def start(self) -> None:
        """:meth:`connect`, then serve in a daemon thread.

        Raises:
            DriverError: The arm cannot be reached (nothing is served).
        """
        self.connect()
        self._thread = threading.Thread(target=self._run, name="conebot-executor", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Stop the thread (the arm holds; an order in progress stays ``preparing``)."""
        with self._wake:
            self._quit = True
            self._commands.put("stop")
            self._wake.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=10.0)
        try:
            self.driver.close()
        except ConebotError:
            pass

    def wake(self) -> None:
        """A new order or a resume: look at the queue now."""
        with self._wake:
            self._wake.notify_all()

    def set_paused(self, paused: bool) -> None:
        """Pause (the arm brakes to a stop along its path and holds) or resume (after a stop,
        a fault or an emergency stop: run the recovery move, then the queue)."""
        self.paused = paused
        self.store.put_setting("paused", "1" if paused else "0", time.time())
        self._commands.put("pause" if paused else "resume")
        self.wake()
        self.notify()

    def stop(self) -> int | None:
        """A controlled stop (category 2): brake along the path, hold; the order fails. The
        queue stays paused until resumed. Returns the stopped order's id, if any."""
        cur = self.current
        self.set_paused(True)
        self._commands.put("stop")
        return None if cur is None else cur.id

    def estop(self, release: bool = False) -> int | None:
        """An emergency stop: hold at once (or cut the torque with ``release``); the order
        fails. Returns its id, if any."""
        cur = self.current
        self.set_paused(True)
        self._commands.put("release" if release else "estop")
        return None if cur is None else cur.id

    def abort(self, order_id: int, status: str, reason: str) -> None:
        """End the order in progress with a controlled stop (``cancelled`` is set by the API;
        ``failed`` with ``reason`` here); then the arm recovers home by itself."""
        cur = self.current
        if cur is not None and cur.id == order_id:
            self._cancel = order_id
            if status == "failed":
                self.store.transition(
                    order_id,
                    ("preparing",),
                    "failed",
                    time.time(),
                    reason=reason,
                    finished_at=time.time(),
                )
            self._commands.put("stop")
        self.wake()

    # --- the thread -------------------------------------------------------------------------
    def _drain(self) -> list[str]:
        out = []
        while not self._commands.empty():
            out.append(self._commands.get_nowait())
        return out

    def _wait(self) -> None:
        with self._wake:
            self._wake.wait(IDLE_S)

    def _run(self) -> None:
        while not self._quit:
            self._idle_read()
            cmds = self._drain()
            if "estop" in cmds or "release" in cmds:
                if "release" in cmds:
                    self.driver.release()
                self._set_state("estop", "emergency stop")
            if self.state in ("stopped", "fault", "estop"):
                if self.paused or self.recovery_error:
                    if self.recovery_error and "resume" in cmds:
                        self.recovery_error = ""  # try again
                    self._wait()
                    continue
                self._set_state("idle")
            if self._recover is not None:
                if self.paused:
                    self._wait()
                    continue
                self._run_recovery()
                continue
            order = None if self.paused else self.store.next_queued()
            if order is None:
                self._wait()
                continue
            try:
                self._serve(order)
            except Exception as exc:  # a bug must not stop the shop: that order fails, logged
                self.store.transition(
                    order.id,
                    ("preparing", "ready"),
                    "failed",
                    time.time(),
                    reason=f"executor error: {type(exc).__name__}: {exc}",
                    finished_at=time.time(),
                )
                self._recover = (0.0, ())
                self.set_paused(True)
                self._set_state("fault", f"executor error: {exc}")
            finally:
                self.current, self._plan, self._tick, self._cancel = None, None, {}, None
                self.notify()

    def _serve(self, order: Order) -> None:
        now = time.time()
        if not self.store.transition(
            order.id, ("queued",), "preparing", now, step="planning", started_at=now
        ):
            return
        self.notify()
        self.current = order
        self._set_state("planning")
        try:
            plan = self.planner.plan_from(order.flavors, self.driver.read().q)
        except DriverError as exc:  # not at home: back to the queue after a recovery
            self.store.transition(order.id, ("preparing",), "queued", time.time(), step="")
            self._recover = (0.0, ())
            self._set_state("idle", str(exc))
            return
        except ConebotError as exc:
            self.store.transition(
                order.id,
                ("preparing",),
                "failed",
                time.time(),
                reason=str(exc),
                finished_at=time.time(),
            )
            self._set_state("idle")
            return
        self._plan = plan
        rec = self.recordings.start(
            order.id, self.cell, plan, self.driver.rate_hz, driver=self.driver.name
        )
        progress = OrderProgress(self.store, order, plan, self.notify, rec.step)

        def on_tick(t: LoopTick) -> None:
            progress.on_tick(t)
            self._tick = progress.tick

        self._set_state("running")
        try:
            result = self._loop(on_tick, rec, progress.counting(self._on_event)).run(
                plan, paused=self.paused
            )
        except DriverError as exc:
            self.store.transition(order.id, ("preparing",), "queued", time.time(), step="")
            self._recover = (0.0, ())
            self._set_state("idle", str(exc))
            return
        finally:
            if why := self.recordings.finish(rec):
                self.store.log("arm", time.time(), order.id, event="no recording", reason=why)
        self._after(result, plan)
        if result.outcome == "done":
            progress.done()
            self._set_state("idle")
            return
        state, order_status = AFTER_RUN[result.outcome]
        cancelled = self._cancel == order.id
        reason = result.reason if not cancelled else "cancelled by the operator"
        self.store.transition(
            order.id,
            ("preparing",),
            order_status,
            time.time(),
            reason=reason,
            finished_at=time.time(),
        )
        if cancelled and result.outcome == "stopped":
            state = "idle"  # a cancel recovers by itself (unless the queue is paused)
        if state in ("fault", "estop") and not self.paused:
            self.set_paused(True)  # the operator resets a fault: resume runs the recovery
        self._set_state(state, reason)
