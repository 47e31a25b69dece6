"""Live safety: a scripted person posted at 30 Hz walks up to the arm, stays, and leaves; the
people feed stops. A real server at speed 1 (real time), the compact arm without fixtures."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import httpx
import numpy as np
import pytest

from conebot.config import load_cell
from conebot.planning import plan_order
from tests.shop.conftest import ShopServer, op, wait_for
from tests.shop.crashing import TINY

HZ = 30.0
RADIUS = 0.2
HAND_RADIUS = 0.08
HAND_MPS = 1.0
WALK_MPS = 1.2


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance from point p to segment ab, written out (independent of conebot.model)."""
    ab = b - a
    L = float(ab @ ab)
    s = 0.0 if L == 0 else min(1.0, max(0.0, float((p - a) @ ab) / L))
    return float(np.linalg.norm(p - (a + s * ab)))


def _separation(points: list[list[float]], people: list[tuple[str, np.ndarray, float]]) -> float:
    """Arm (links 1..4 as capsules between joint origins, the cone at the TCP) to the people."""
    g = load_cell(TINY).geometry
    P = np.array(points)
    out = np.inf
    for _, c, r in people:
        d = [_segment_distance(c, P[i], P[i + 1]) - g.link_radius[i] for i in range(4)]
        d.append(float(np.linalg.norm(c - P[-1])) - g.cone_radius)
        out = min(out, min(d) - r)
    return float(out)


def _people(t: float) -> list[tuple[str, np.ndarray, float]]:
    """The script, t from the start [s]: a walker comes in along x from 4 m to 0.8 m (the arm
    slows), then reaches a hand in next to joint 2 for 2 s (a new track, it ends inside
    S_p: the arm stops), then walks out again (the arm resumes)."""
    x_near, x_far = 0.8, 4.0  # first seen outside the arm's S_p at full speed (~1.6 m here)
    t_in = (x_far - x_near) / WALK_MPS
    if t < t_in:
        x = x_far - WALK_MPS * t
    elif t < t_in + 3.0:
        x = x_near
    else:
        x = min(x_far, x_near + WALK_MPS * (t - t_in - 3.0))
    out = [("walker", np.array([x, 0.0, 0.4]), RADIUS)]
    if t_in + 0.5 <= t < t_in + 2.5:  # the hand moves at 1 m/s from the walker to joint 2
        a, b = np.array([x_near - 0.1, 0.0, 0.4]), np.array([0.2, 0.0, 0.3])  # from within
        u = min(1.0, (t - t_in - 0.5) * HAND_MPS / float(np.linalg.norm(b - a)))
        out.append(("hand", a + u * (b - a), HAND_RADIUS))
    return out


class Feed:
    """A vision system: posts a frame at 30 Hz in a thread (``people(t)``, or nobody)."""

    def __init__(self, url: str) -> None:
        self.people: Callable[[float], list[tuple[str, np.ndarray, float]]] | None = None
        self.running = True
        self.frames = self.refused = 0
        self._c = httpx.Client(base_url=url, timeout=5)
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while self.running:
            t = time.time()
            script = self.people
            people = (
                []
                if script is None
                else [
                    {"id": n, "position": c.tolist(), "radius": r, "timestamp": t}
                    for n, c, r in script(t)
                ]
            )
            try:
                r = self._c.post("/api/people", json={"people": people, "timestamp": t})
                self.frames += 1
                self.refused += r.status_code != 200  # only ever for a frame held too long
            except httpx.TransportError:
                self.refused += 1
            time.sleep(max(0.0, 1 / HZ - (time.time() - t)))

    def close(self) -> None:
        self.running = False
        self._t.join(5)


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    srv = ShopServer(tmp_path_factory.mktemp("live") / "shop.sqlite", speed=1.0, cell=TINY)
    srv.start()
    yield srv
    srv.stop()


# a live server fed in wall-clock time from this process: a scheduling stall of the
# 2-core CI machine (or a late monitor tick: issue 25's note asks which) failed it 1 run in ~3;
# one rerun, and a second failure fails the suite
@pytest.mark.flaky(reruns=1)
def test_a_person_walking_up_slows_and_stops_the_arm_which_resumes(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=5)
    ssm = load_cell(TINY).ssm
    sp_min = (
        ssm.human_speed_mps * ssm.reaction_time_s
        + ssm.intrusion_m
        + ssm.sensor_uncertainty_m
        + ssm.robot_uncertainty_m
    )  # S_p of a standing arm
    oid = c.post("/api/orders", json={"flavors": ["chocolate"]}).json()["id"]
    feed = Feed(server.url)
    try:
        wait_for(c, oid, "preparing")
        while c.get(f"/api/orders/{oid}").json()["step"] == "planning":
            time.sleep(0.02)
        t0 = time.time()
        feed.people = lambda t: _people(t - t0)
        samples = []
        while time.time() - t0 < 30.0:  # until the cycle is over (the walker long gone)
            arm = c.get("/api/operator/state", headers=op()).json()["arm"]
            if arm["order_id"] != oid:
                break
            samples.append(
                (arm["rate"], _separation(arm["points_m"], _people(time.time() - t0)), arm["sigma"])
            )
            time.sleep(1 / HZ)
    finally:
        feed.close()
    o = wait_for(c, oid, "ready", timeout=20)
    rate = np.array([s[0] for s in samples])
    sep = np.array([s[1] for s in samples])
    moving = rate > 0
    # within one sensor period of motion of the person and the sampling lag: never inside S_p
    lag = WALK_MPS * 2.0 / HZ
    assert sep[moving].min() >= sp_min - lag, (sep[moving].min(), sp_min)
    assert sep.min() < 2 * sp_min  # the walker did come close
    ev = [
        e
        for e in c.get("/api/operator/state", headers=op()).json()["events"]
        if e["order_id"] == oid and e["kind"] == "ssm"
    ]
    kinds = [e["event"] for e in ev]
    assert "slowdown" in kinds and "stop" in kinds and "resume" in kinds, kinds
    assert kinds.index("stop") < len(kinds) - 1 - kinds[::-1].index("resume"), kinds
    # a moving arm slows down before it stops; one standing at a station (the walker came
    # during a dwell: where in the cycle depends on the wall clock) does not start its move
    starts = {seg.start_s for seg in plan_order(["chocolate"], load_cell(TINY)).segments}
    for i, e in enumerate(ev):
        if e["event"] == "stop":
            before = ev[i - 1]["event"] if i else ""
            assert before in ("slowdown", "resume") or e["plan_time_s"] in starts, (i, ev)
    for e in ev:
        if e["event"] in ("slowdown", "stop") and e["who"] != "stale people data":
            assert e["who"] in ("walker", "hand")
            # the walker comes in from outside S_p: the arm slows (and stops) before S_p. The
            # hand is a new track that appears inside the walker's sphere, already inside the
            # arm's S_p (an intrusion no monitor can prevent): for it the test asks that the arm
            # brakes — the stop by the hand asserted below — not that it stopped in advance.
            # An arm at rest (at a station or the start of a move) reports the S_p of a standing
            # arm and starts no faster than the walker allows: it never moves closer.
            standing = [
                v * ssm.reaction_time_s + sp_min - ssm.human_speed_mps * ssm.reaction_time_s
                for v in (ssm.human_speed_mps, ssm.human_speed_near_mps)
            ]
            at_rest = min(abs(e["protective_m"] - x) for x in standing) < 1e-9
            if e["who"] == "walker" and not at_rest:
                # it slowed before S_p, as measured: the feed comes in frames, so between two
                # ticks the measured walker can jump nearer by the walk since the last frame —
                # up to the staleness bound (later, the arm brakes for stale data) — while the
                # monitor's look-ahead covers one tick; the true walker is covered by T_r
                frame_jump = WALK_MPS * ssm.stale_after_s
                assert e["separation_m"] >= e["protective_m"] - frame_jump
    # someone stopped it: the hand, or the walker first when the arm was already close (the
    # script runs on the wall clock, so where the arm is in its cycle when they come varies)
    assert any(e["event"] == "stop" and e["who"] in ("hand", "walker") for e in ev), ev
    assert feed.refused <= 0.05 * feed.frames, (feed.refused, feed.frames)
    # the order counts every stop it met while it was made (up to its ready; two in one control
    # cycle were counted as one); the walker runs on the wall clock, so on a loaded machine the
    # stop may come after the hand-over instead
    log = c.get("/api/operator/events", params={"order_id": oid}, headers=op()).json()["events"]
    ready = next(e["t"] for e in log if e["kind"] == "status" and e.get("status") == "ready")
    made = sum(e["kind"] == "ssm" and e["event"] == "stop" and e["t"] < ready for e in log)
    assert o["ssm_stops"] == made
    assert made == 0 or o["delay_s"] > 0.5
    stopped = rate == 0
    assert stopped.any() and (~stopped[np.argmax(stopped) :]).any()  # stopped, then moved on


def test_people_data_that_stops_arriving_stops_the_arm(server: ShopServer) -> None:
    c = httpx.Client(base_url=server.url, timeout=5)
    oid = c.post("/api/orders", json={"flavors": ["vanilla"]}).json()["id"]

    def until(cond: Callable[[dict], bool]) -> dict:  # type: ignore[type-arg]
        t0 = time.time()
        while time.time() - t0 < 20:
            arm = c.get("/api/operator/state", headers=op()).json()["arm"]
            if cond(arm):
                return arm  # type: ignore[no-any-return]
            time.sleep(0.01)
        raise AssertionError("condition not reached")

    feed = Feed(server.url)  # nobody in the cell, reported at 30 Hz
    try:
        until(lambda a: a["order_id"] == oid and a.get("rate", 0) == 1.0)
    finally:
        feed.close()  # the vision system goes quiet
    # how soon it stops is tested on an injected clock (tests/shop/test_seen.py); here, that
    # the server's feed, executor and state API do it at all
    arm = until(lambda a: a["rate"] == 0.0)
    assert arm["binding"] == "stale people data"
    sigma, q_cmd = arm["sigma"], arm["q_cmd_rad"]
    time.sleep(0.5)
    arm = c.get("/api/operator/state", headers=op()).json()["arm"]
    assert arm["rate"] == 0.0 and arm["binding"] == "stale people data"
    # σ only advances where the arm stands (a dwell), never in a move: whether it advanced or
    # not, the set point has not moved
    assert arm["sigma"] >= sigma
    np.testing.assert_array_equal(arm["q_cmd_rad"], q_cmd)
    ev = [
        e
        for e in c.get("/api/operator/state", headers=op()).json()["events"]
        if e["order_id"] == oid and e["kind"] == "ssm"
    ]
    assert any(e["event"] == "stop" and e["who"] == "stale people data" for e in ev), ev
    feed = Feed(server.url)  # data again: the arm resumes and the order is served
    try:
        assert wait_for(c, oid, "ready", timeout=20)["ssm_stops"] >= 1
    finally:
        feed.close()


def test_operator_stop_fails_the_order_in_progress_and_cancel_ends_a_queued_one(
    server: ShopServer,
) -> None:
    c = httpx.Client(base_url=server.url, timeout=5)
    feed = Feed(server.url)
    try:
        oid = c.post("/api/orders", json={"flavors": ["mango"]}).json()["id"]
        wait_for(c, oid, "preparing")
    finally:
        feed.close()  # no more people data: the arm holds wherever it is, the order in progress
    assert c.get(f"/api/orders/{oid}").json()["status"] == "preparing"
    r = c.post("/api/operator/stop", headers=op())
    assert r.status_code == 200 and r.json() == {"paused": True, "stopped": oid}
    o = wait_for(c, oid, "failed")
    assert o["reason"] == "stopped by the operator" and o["finished_at"] is not None
    queued = c.post("/api/orders", json={"flavors": ["vanilla"]}).json()["id"]
    time.sleep(0.3)
    assert c.get(f"/api/orders/{queued}").json()["status"] == "queued"  # paused by the stop
    r = c.post(f"/api/orders/{queued}/cancel", headers=op())
    assert r.status_code == 200 and r.json()["status"] == "cancelled"
    r = c.post(f"/api/orders/{queued}/cancel", headers=op())  # not twice
    assert r.status_code == 422 and r.json()["allowed"] == "queued or preparing"
    r = c.post(f"/api/orders/{oid}/collected", headers=op())  # a failed cone is not collected
    assert r.status_code == 422 and r.json()["value"] == "failed"
    assert c.post("/api/operator/resume", headers=op()).json() == {"paused": False}
