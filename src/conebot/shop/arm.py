"""The arm under the executor: its states, the control loop that moves it, and its recovery.

:class:`ShopArm` is what :class:`~conebot.shop.executor.Executor` is built on: the state
(:data:`STATES`), the arm as last measured (and, apart, as commanded) that
:meth:`~ShopArm.snapshot` reports, a :class:`~conebot.robot.loop.ControlLoop` per plan (the
operator's commands are consumed between its cycles), and the recovery move::

    idle → planning → running (⇄ holding: paused, stale people data, SSM) → idle
    running → stopping (braking along the path) → stopped → recovering → idle
    running → fault (a driver fault, a tracking error)   → (operator resume) → recovering
    running → estop (emergency stop: held at once)        → (operator resume) → recovering

**Recovery.** From the *measured* configuration, a verified, SSM-monitored move home (or to a
``discard`` station while a cone is held; :func:`~conebot.planning.recovery.plan_recovery`);
if none verifies, the shop stays stopped, saying why."""

from __future__ import annotations

import queue
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import ConebotError
from conebot.model.cell import Cell
from conebot.model.kinematics import joint_origins, tcp_position
from conebot.planning.recovery import plan_recovery, what_the_arm_holds
from conebot.robot.clock import Clock
from conebot.robot.driver import Driver, DriverError, JointState
from conebot.robot.ideal import PositionFile
from conebot.robot.loop import ControlLoop, LoopTick, People, RunResult
from conebot.shop.people import PeopleFeed
from conebot.shop.progress import log_loop_event
from conebot.shop.recordings import NOT_RECORDED, OrderRecording
from conebot.shop.seen import seen_people
from conebot.shop.store import Order, Store
from conebot.trajectory.plan import Plan

STATES = ("idle", "planning", "running", "stopping", "stopped", "recovering", "fault", "estop")
"""The executor's states (see the module docstring)."""
ORDER_STATUS = {"planning": "preparing", "running": "preparing", "stopping": "preparing"}
"""The order status while the executor is in a state (other states have no order running)."""
AFTER_RUN = {
    "stopped": ("stopped", "failed"),
    "estopped": ("estop", "failed"),
    "fault": ("fault", "failed"),
    "tracking": ("fault", "failed"),
    "blocked": ("idle", "failed"),
}
"""A run's outcome → (the executor's next state, the order's status)."""
DISCARD = "discard"
"""A cell station where a half-made cone is left, if the cell has one."""


class ShopArm:
    """The arm as the executor runs it: its state, its control loop, its recovery move.

    Args:
        store: The orders (state changes and loop events are logged there).
        cell: The cell.
        feed: The live people feed.
        driver: The arm.
        clock: The driver's clock.
        notify: Called (from the executor's thread) after every change it stores.
        memory: Where a simulated arm's measured position is kept across processes.
    """

    def __init__(
        self,
        store: Store,
        cell: Cell,
        feed: PeopleFeed,
        driver: Driver,
        clock: Clock,
        *,
        notify: Callable[[], None] = lambda: None,
        memory: PositionFile | None = None,
    ) -> None:
        self.store, self.cell, self.feed = store, cell, feed
        self.driver, self.clock, self.notify, self.memory = driver, clock, notify, memory
        self.paused = store.setting("paused", "0") == "1"
        self.state, self.why = "idle", ""
        self.current: Order | None = None
        self._commands: queue.SimpleQueue[str] = queue.SimpleQueue()
        self._plan: Plan | None = None
        self._tick: dict[str, Any] = {}
        self._js: JointState | None = None
        self._q_cmd: FloatArray | None = None
        self._recover: tuple[float, tuple[str, ...]] | None = None  # (payload, near stations)
        self.recovery_error = ""

    def snapshot(self) -> dict[str, Any]:
        """The arm as measured (and, apart, as commanded), the state, the order, σ, the rate."""
        cur, plan, tick, js, qc = self.current, self._plan, dict(self._tick), self._js, self._q_cmd
        arm = self.cell.arm
        q = js.q if js is not None else None
        out: dict[str, Any] = {
            "state": self.state,
            "why": self.why,
            "paused": self.paused,
            "driver": self.driver.name,
            "order_id": None if cur is None else cur.id,
            "cycle_s": None if plan is None or cur is None else plan.cycle_time_s,
            "q_rad": None if q is None else q.tolist(),
            "q_cmd_rad": None if qc is None else qc.tolist(),
            "points_m": None
            if q is None
            else np.vstack([joint_origins(arm, q), tcp_position(arm, q)]).tolist(),
            "faults": [] if js is None else [str(f) for f in js.faults],
            "recovery_error": self.recovery_error,
            **tick,
        }
        return out

    # --- the state and the arm --------------------------------------------------------------
    def _set_state(self, state: str, why: str = "") -> None:
        if (state, why) != (self.state, self.why):
            self.state, self.why = state, why
            self.store.log(
                "arm",
                time.time(),
                None if self.current is None else self.current.id,
                event="state",
                state=state,
                why=why,
            )
            self.notify()

    def _at_home(self, q: FloatArray) -> bool:
        tol = self.cell.driver.station_tolerance
        return any(float(np.max(np.abs(q - o))) <= tol for o in self.cell.station("home").options)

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

    # --- the control loop -------------------------------------------------------------------
    def _loop(
        self,
        on_tick: Callable[[LoopTick], None] | None = None,
        rec: OrderRecording = NOT_RECORDED,
        on_event: Callable[..., None] | None = None,
    ) -> ControlLoop:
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

        return ControlLoop(
            self.driver,
            self.cell,
            self.clock,
            people=self._people,
            command=command,
            on_tick=rec.tick(tick),
            on_read=rec.on_read,
            on_event=rec.event(on_event or self._on_event),
            trace=False,
        )

    def _on_event(self, kind: str, f: dict[str, Any]) -> None:
        log_loop_event(self.store, None if self.current is None else self.current.id, kind, f)
        self.notify()

    def _people(self, _t: float) -> People:
        return seen_people(self.feed, self.cell.ssm, time.time())

    # --- the recovery move ------------------------------------------------------------------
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
        self.store.log(
            "arm",
            time.time(),
            event="recovery",
            goal=goal,
            duration_s=plan.cycle_time_s,
            from_q_rad=q.tolist(),
        )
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
