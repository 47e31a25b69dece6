"""The people feed's staleness follows the tracker's configured rate: the cell's ``[ssm]
sensor_period_s × stale_periods``, never a fixed 30 Hz.

A real server at speed 1 (real time) on the tiny cell with its ``[ssm]`` table replaced, fed by
a tracker at 10 Hz or 30 Hz that stamps each frame when its camera saw it and posts it
:data:`LATENCY_S` later (a camera-based tracker's processing). What the arm did is read from
``/api/operator/state`` (``binding`` is "stale people data" while the data is stale) and from
the order's event log.
"""

from __future__ import annotations

import re
import threading
import time
from pathlib import Path

import httpx
import pytest

from conebot.config import load_cell
from conebot.safety.ssm import STALE
from tests.shop.conftest import ShopServer, op, wait_for
from tests.shop.crashing import TINY

LATENCY_S = 0.05
"""From the camera's exposure to the post [s]: half a frame of a 10 Hz tracker."""
STALE_PERIODS = 3
"""The default N: only the sensor period differs between the cells."""
START_S = 60.0
"""Longest wait for the arm to start an order (planning it) [s]."""
MAX_DELAY_S = 0.05
"""Delay an order may gather without being held (rounding of the loop's clock) [s]."""


def _cell(tmp: Path, period_s: float) -> str:
    """The tiny cell with ``[ssm] sensor_period_s = period_s``, ``stale_periods = 3``."""
    text = Path(TINY).read_text("utf-8")
    text = re.sub(
        r"\[ssm\].*",
        f"[ssm]\nsensor_period_s = {period_s!r}\nstale_periods = {STALE_PERIODS}\n",
        text,
        flags=re.S,
    )
    path = tmp / f"tiny-{1 / period_s:.0f}hz.toml"
    path.write_text(text, "utf-8")
    assert load_cell(str(path)).ssm.stale_after_s == pytest.approx(period_s * STALE_PERIODS)
    return str(path)


class Tracker:
    """Posts an empty frame (nobody in the cell) ``hz`` times a second from a thread, each
    stamped :data:`LATENCY_S` before it is posted."""

    def __init__(self, url: str, hz: float) -> None:
        self.hz, self.running, self.frames, self.refused = hz, True, 0, 0
        self._c = httpx.Client(base_url=url, timeout=5)
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        t0 = time.time()
        while self.running:
            r = self._c.post(
                "/api/people", json={"people": [], "timestamp": time.time() - LATENCY_S}
            )
            self.frames += 1
            self.refused += r.status_code != 200
            time.sleep(max(0.0, t0 + self.frames / self.hz - time.time()))  # no drift

    def close(self) -> None:
        self.running = False
        self._t.join(5)
        self._c.close()


def _serve(
    srv: ShopServer, hz: float, watch_s: float
) -> tuple[
    list[dict],
    list[dict],
    int,  # type: ignore[type-arg]
    Tracker,
]:
    """Feed at ``hz``, order a vanilla cone, and once the arm runs it (planning, the first
    time with its compilation, can take seconds on a loaded machine) sample the arm for
    ``watch_s`` or until the order is ready: (arm samples, the order's SSM events, the order
    id, the tracker)."""
    c = httpx.Client(base_url=srv.url, timeout=5)
    tracker = Tracker(srv.url, hz)
    samples: list[dict] = []  # type: ignore[type-arg]
    try:
        time.sleep(0.5)  # the feed is running before the arm moves
        oid = c.post("/api/orders", json={"flavors": ["vanilla"]}).json()["id"]
        wait_for(c, oid, "preparing")
        t0 = time.time()
        while time.time() - t0 < START_S:  # until the control loop's first tick
            arm = c.get("/api/operator/state", headers=op()).json()["arm"]
            if arm["order_id"] == oid and arm.get("rate") is not None:
                break
            time.sleep(0.02)
        t0 = time.time()
        while time.time() - t0 < watch_s:
            arm = c.get("/api/operator/state", headers=op()).json()["arm"]
            if arm["order_id"] != oid or arm.get("rate") is None:
                break  # ready and done
            samples.append(arm)
            time.sleep(0.02)
        ev = [
            e
            for e in c.get("/api/operator/state", headers=op()).json()["events"]
            if e["order_id"] == oid and e["kind"] == "ssm"
        ]
    finally:
        tracker.close()
    return samples, ev, oid, tracker


@pytest.fixture(scope="module")
def ten_hz_cell(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    tmp = tmp_path_factory.mktemp("rate10")
    srv = ShopServer(tmp / "shop.sqlite", speed=1.0, cell=_cell(tmp, 0.1)).start()
    yield srv
    srv.stop()


# a live server fed in wall-clock time from this process: a scheduling stall of the
# 2-core CI machine (not the monitor) has failed it 1 run in ~3 (issue 25's note);
# one rerun, and a second failure fails the suite
@pytest.mark.flaky(reruns=1)
@pytest.mark.parametrize("hz", [10.0, 30.0])
def test_a_tracker_at_or_above_the_configured_rate_keeps_the_arm_running(
    ten_hz_cell: ShopServer, hz: float
) -> None:
    samples, ev, oid, tracker = _serve(ten_hz_cell, hz, watch_s=30.0)
    c = httpx.Client(base_url=ten_hz_cell.url, timeout=5)
    o = wait_for(c, oid, "ready", timeout=30)
    # a frame is refused only if the server took it up 0.25 s late (a loaded machine)
    assert tracker.refused <= 0.05 * tracker.frames, (tracker.refused, tracker.frames)
    assert samples and not [s for s in samples if s["binding"] == STALE], samples
    assert not [e for e in ev if e["who"] == STALE], ev
    assert o["ssm_stops"] == 0
    assert o["delay_s"] <= MAX_DELAY_S  # plan time kept pace with the loop's: never slowed


def test_a_10_hz_tracker_on_a_cell_configured_for_30_hz_brakes_the_arm_for_stale_data(
    tmp_path: Path,
) -> None:
    # the same feed as above; the cell says 30 Hz, so its frames are stale after 0.1 s, and
    # each one is 0.05 s old when it comes and 0.15 s old when the next one does
    srv = ShopServer(tmp_path / "shop.sqlite", speed=1.0, cell=_cell(tmp_path, 1 / 30)).start()
    try:
        samples, ev, _, tracker = _serve(srv, 10.0, watch_s=4.0)
    finally:
        srv.stop()
    stale = [s for s in samples if s["binding"] == STALE]
    assert len(stale) >= 0.2 * len(samples) > 0, (len(stale), len(samples))
    assert min(s["rate"] for s in stale) < 0.9  # braking, every frame period
    braked = [e for e in ev if e["who"] == STALE and e["event"] in ("slowdown", "stop")]
    assert braked, ev  # and the log says why (one line per change of regime, not per frame)
    assert tracker.refused <= 0.5 * tracker.frames  # mostly taken, then late: not refused
