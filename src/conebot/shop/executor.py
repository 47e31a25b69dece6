"""The robot executor: the order lifecycle as a state machine, on a driver that knows the arm.

The executor serves one order at a time, in queue order. It never advances the arm itself:
each order's verified plan is streamed to a :mod:`conebot.robot` driver by a
:class:`~conebot.robot.loop.ControlLoop` (read the arm → tracking and fault checks → the SSM
monitor on the measured configuration → write the set point), and everything it reports
about the arm — :meth:`Executor.snapshot` — is the driver's last measured state, with the
commanded configuration beside it.

States (:data:`STATES`)::

    idle → planning → running (⇄ holding: paused, stale people data, SSM) → idle
    running → stopping (braking along the path) → stopped → recovering → idle
    running → fault (a driver fault, a tracking error)   → (operator resume) → recovering
    running → estop (emergency stop: held at once)        → (operator resume) → recovering

**Recovery.** After a stop, a cancel, a fault, an emergency stop or a crash the arm is not at a
station: the executor plans a verified move from the *measured* configuration home
(:func:`~conebot.planning.recovery.plan_recovery`; to a ``discard`` station instead if the cell
has one and a cone is held) and runs it, SSM-monitored — at once after a cancel or a blocked
cycle, when the operator resumes after a stop, a fault or an emergency stop, and before
anything else at start-up if the arm is not at home. If none verifies, the shop stays stopped
and says why. Every order starts from the measured configuration: within the cell's
``station_tolerance`` of the plan's home, else the recovery comes first.

Operator commands arrive on a queue and are consumed between control cycles. Order statuses
follow :data:`ORDER_STATUS`; every step, slow-down, stop and fault is logged in the store.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConebotError
from conebot.model.cell import Cell
from conebot.model.kinematics import joint_origins, tcp_position
from conebot.planning.recovery import plan_recovery, what_the_arm_holds, worst_case_hold
from conebot.robot.clock import Clock
from conebot.robot.driver import Driver, DriverError, JointState
from conebot.robot.ideal import PositionFile
from conebot.robot.loop import ControlLoop, LoopTick, People, RunResult
from conebot.shop.people import PeopleFeed
from conebot.shop.planner import Planner
from conebot.shop.progress import OrderProgress, log_loop_event
from conebot.shop.recordings import NOT_RECORDED, OrderRecording, Recordings
from conebot.shop.seen import seen_people
from conebot.shop.store import Order, Store
from conebot.trajectory.plan import Plan

IDLE_S = 0.2
"""Longest the executor waits for a new order or a resume before looking again [s]."""
STATES = ("idle", "planning", "running", "stopping", "stopped", "recovering", "fault", "estop")
"""The executor's states (see the module docstring)."""
ORDER_STATUS = {"planning": "preparing", "running": "preparing", "stopping": "preparing"}
"""The order status while the executor is in a state (other states have no order running)."""
AFTER_RUN = {"stopped": ("stopped", "failed"), "estopped": ("estop", "failed"),
             "fault": ("fault", "failed"), "tracking": ("fault", "failed"),
             "blocked": ("idle", "failed")}  # fmt: skip
"""A run's outcome → (the executor's next state, the order's status)."""
DISCARD = "discard"
"""A cell station where a half-made cone is left, if the cell has one."""


class Executor:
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

    def __init__(self, store: Store, cell: Cell, feed: PeopleFeed, planner: Planner,
                 driver: Driver, clock: Clock, *, notify: Callable[[], None] = lambda: None,
                 memory: PositionFile | None = None,
                 recordings: Recordings | None = None) -> None:  # fmt: skip
        self.store, self.cell, self.feed, self.planner = store, cell, feed, planner
        self.driver, self.clock, self.notify, self.memory = driver, clock, notify, memory
        self.recordings = recordings or Recordings(".", keep=0)  # None: nothing is recorded
        self.paused = store.setting("paused", "0") == "1"
        self.state, self.why = "idle", ""
        self.current: Order | None = None
        self._wake = threading.Condition()
        self._quit = False
        self._commands: queue.SimpleQueue[str] = queue.SimpleQueue()
        self._cancel: int | None = None
        self._thread: threading.Thread | None = None
        self._plan: Plan | None = None
        self._tick: dict[str, Any] = {}
        self._js: JointState | None = None
        self._q_cmd: FloatArray | None = None
        self._recover: tuple[float, tuple[str, ...]] | None = None  # (payload, near stations)
        self.recovery_error = ""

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
                self.store.transition(order_id, ("preparing",), "failed", time.time(),
                                      reason=reason, finished_at=time.time())  # fmt: skip
            self._commands.put("stop")
        self.wake()

    def snapshot(self) -> dict[str, Any]:
        """The arm as measured (and, apart, as commanded), the state, the order, σ, the rate."""
        cur, plan, tick, js, qc = self.current, self._plan, dict(self._tick), self._js, self._q_cmd
        arm = self.cell.arm
        q = js.q if js is not None else None
        out: dict[str, Any] = {
            "state": self.state, "why": self.why, "paused": self.paused,
            "driver": self.driver.name, "order_id": None if cur is None else cur.id,
            "cycle_s": None if plan is None or cur is None else plan.cycle_time_s,
            "q_rad": None if q is None else q.tolist(),
            "q_cmd_rad": None if qc is None else qc.tolist(),
            "points_m": None if q is None else
            np.vstack([joint_origins(arm, q), tcp_position(arm, q)]).tolist(),
            "faults": [] if js is None else [str(f) for f in js.faults],
            "recovery_error": self.recovery_error, **tick}  # fmt: skip
        return out

    # --- the thread -------------------------------------------------------------------------
    def _set_state(self, state: str, why: str = "") -> None:
        if (state, why) != (self.state, self.why):
            self.state, self.why = state, why
            self.store.log("arm", time.time(), None if self.current is None else self.current.id,
                           event="state", state=state, why=why)  # fmt: skip
            self.notify()

    def _at_home(self, q: FloatArray) -> bool:
        tol = self.cell.driver.station_tolerance
        return any(float(np.max(np.abs(q - o))) <= tol for o in self.cell.station("home").options)

    def _drain(self) -> list[str]:
        out = []
        while not self._commands.empty():
            out.append(self._commands.get_nowait())
        return out

    def _idle_read(self) -> None:
        """Read the arm between runs. Nothing streams then, so the driver's watchdog holds the
        arm by itself (as designed): its ``watchdog`` faults are not shown as faults here;
        the next run's hold re-arms it."""
        try:
            js = self.driver.read()
        except DriverError as exc:
            self._set_state("fault", str(exc))
            return
        self._js = replace(js, faults=tuple(f for f in js.faults if f.kind != "watchdog"))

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
                self.store.transition(order.id, ("preparing", "ready"), "failed", time.time(),
                                      reason=f"executor error: {type(exc).__name__}: {exc}",
                                      finished_at=time.time())  # fmt: skip
                self._recover = (0.0, ())
                self.set_paused(True)
                self._set_state("fault", f"executor error: {exc}")
            finally:
                self.current, self._plan, self._tick, self._cancel = None, None, {}, None
                self.notify()

    def _loop(self, on_tick: Callable[[LoopTick], None] | None = None,
              rec: OrderRecording = NOT_RECORDED, on_event: Callable[..., None] | None = None
              ) -> ControlLoop:  # fmt: skip
        def tick(t: LoopTick) -> None:
            self._js, self._q_cmd = t.state, t.q_cmd
            if self.memory is not None:
                self.memory.write(t.state.q)
            if on_tick is not None:
                on_tick(t)

        def command() -> str | None:
            try:
                return self._commands.get_nowait()
            except queue.Empty:
                return None

        return ControlLoop(self.driver, self.cell, self.clock, people=self._people,
                           command=command, on_tick=rec.tick(tick), on_read=rec.on_read,
                           on_event=rec.event(on_event or self._on_event), trace=False)  # fmt: skip

    def _on_event(self, kind: str, f: dict[str, Any]) -> None:
        log_loop_event(self.store, None if self.current is None else self.current.id, kind, f)
        self.notify()

    def _people(self, _t: float) -> People:
        return seen_people(self.feed, self.cell.ssm, time.time())

    def _after(self, result: RunResult, plan: Plan) -> None:
        """Where the arm ended: home after a whole cycle, else a recovery is due."""
        self._js = result.state
        done = self._at_home(result.state.q) and result.outcome == "done"
        self._recover = None if done else what_the_arm_holds(self.cell, plan, result.sigma)

    def _run_recovery(self) -> None:
        if self._recover is None:
            return
        held, near = self._recover
        self._set_state("recovering", "planning a recovery move")
        q = self.driver.read().q
        goal = DISCARD if held > 0 and DISCARD in self.cell.stations else "home"
        try:
            plan = plan_recovery(self.cell, q, goal=goal, payload_kg=held, near=near)
        except ConebotError as exc:
            self.recovery_error = str(exc)
            self.store.log("arm", time.time(), event="no recovery", reason=str(exc))
            self._set_state("stopped", str(exc))
            return
        self.store.log("arm", time.time(), event="recovery", goal=goal,
                       duration_s=plan.cycle_time_s, from_q_rad=q.tolist())  # fmt: skip
        self._plan = plan
        self._set_state("recovering", f"moving to {goal}")
        try:
            result = self._loop().run(plan)
        except DriverError as exc:
            self._set_state("fault", str(exc))
            return
        finally:
            self._plan = None
        self._after(result, plan)
        if result.outcome == "done":
            self._recover = None
            self._set_state("idle")
        else:
            state = AFTER_RUN[result.outcome][0]
            self._set_state("stopped" if state == "idle" else state, result.reason)

    def _serve(self, order: Order) -> None:
        now = time.time()
        if not self.store.transition(order.id, ("queued",), "preparing", now, step="planning",
                                     started_at=now):  # fmt: skip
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
            self.store.transition(order.id, ("preparing",), "failed", time.time(),
                                  reason=str(exc), finished_at=time.time())  # fmt: skip
            self._set_state("idle")
            return
        self._plan = plan
        rec = self.recordings.start(order.id, self.cell, plan, self.driver.rate_hz,
                                    driver=self.driver.name)  # fmt: skip
        progress = OrderProgress(self.store, order, plan, self.notify, rec.step)

        def on_tick(t: LoopTick) -> None:
            progress.on_tick(t)
            self._tick = progress.tick

        self._set_state("running")
        try:
            result = self._loop(on_tick, rec, progress.counting(self._on_event)).run(
                plan, paused=self.paused)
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
        self.store.transition(order.id, ("preparing",), order_status, time.time(),
                              reason=reason, finished_at=time.time())  # fmt: skip
        if cancelled and result.outcome == "stopped":
            state = "idle"  # a cancel recovers by itself (unless the queue is paused)
        if state in ("fault", "estop") and not self.paused:
            self.set_paused(True)  # the operator resets a fault: resume runs the recovery
        self._set_state(state, reason)

