"""The operator's 3-D view in a real headless Chromium against a real ``conebot shop``: the
canvas changes while the arm moves and not while it is paused (pixels, read back as PNG), the
scene carries the commanded arm and the plan's path, and a past order replays.

The frame rate is measured by ``benchmarks/bench_view3d.py`` (docs/benchmarks.md), not here.
"""

from __future__ import annotations

import io
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from conebot.config import load_cell
from conebot.model.kinematics import tcp_position
from tests.shop.conftest import TOKEN, ShopServer, op, wait_for
from tests.shop.crashing import TINY
from tests.shop.test_pages import in_chromium

Image = pytest.importorskip("PIL.Image")
POLL_S = 0.1
MOVED_RAD = 0.05
"""A joint moved this far between two frames [rad]: the drawn arm moves visibly."""


def pixels(page) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The 3-D canvas as the page shows it, (H, W, 3) uint8 (an element screenshot)."""
    png = page.locator("#arm3d").screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def until(page, js: str, timeout_s: float = 60.0):  # type: ignore[no-untyped-def]
    """Poll a JavaScript expression until it is truthy (the page's CSP forbids
    ``wait_for_function``'s eval); return its value."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        v = page.evaluate(js)
        if v:
            return v
        time.sleep(POLL_S)
    raise AssertionError(f"timed out waiting for {js}")


def still_arm(page, settle_s: float = 0.6, timeout_s: float = 30.0) -> list[float]:  # type: ignore[no-untyped-def]
    """Wait until the measured q the page has is the same twice ``settle_s`` apart."""
    t0 = time.monotonic()
    q = page.evaluate("window.armState.q_rad")
    while time.monotonic() - t0 < timeout_s:
        time.sleep(settle_s)
        q2 = page.evaluate("window.armState.q_rad")
        if q2 == q:
            return q  # type: ignore[no-any-return]
        q = q2
    raise AssertionError("the arm never stood still")


def test_live_3d_view_moves_with_the_arm_holds_when_paused_and_replays(tmp_path: Path) -> None:
    in_chromium(
        ShopServer(tmp_path / "shop.sqlite", speed=1.0, cell=TINY).start(wait=False), _scenario
    )


def _scenario(browser, srv: ShopServer) -> None:  # type: ignore[no-untyped-def]
    api = httpx.Client(base_url=srv.url, timeout=30)
    cell = load_cell(TINY)
    page = browser.new_page(viewport={"width": 1000, "height": 900})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
    page.on(
        "request",
        lambda r: (
            None if r.url.startswith(srv.url) else errors.append(f"off-site request: {r.url}")
        ),
    )
    page.goto(srv.url + "/operator")
    page.fill("#token", TOKEN)
    page.click("#signin")
    # the scene, the first streamed arm state (read below) and a drawn frame
    until(
        page,
        "!!(window.cellScene && window.armState && window.view3d && window.view3d.rendered > 0)",
    )
    # the scene's stations are the cell's, as the config loader reads them
    got = {s["name"]: s["tcp_m"] for s in page.evaluate("window.cellScene.stations")}
    for name, st in cell.stations.items():
        np.testing.assert_allclose(got[name], tcp_position(cell.arm, st.options[0]), atol=1e-9)
    np.testing.assert_allclose(got["home"], [0.30, 0.00, 0.42], atol=1e-6)  # tiny.toml
    q_home = page.evaluate("window.armState.q_rad")

    oid = api.post("/api/orders", json={"flavors": ["vanilla", "mango"]}).json()["id"]
    until(page, f"window.armState.order_id === {oid} && window.armState.state === 'running'")
    q_a, a = page.evaluate("window.armState.q_rad"), pixels(page)
    for _ in range(40):  # two frames 0.3 s apart with the arm moving between them (not dwelling)
        time.sleep(0.3)
        q_b, b = page.evaluate("window.armState.q_rad"), pixels(page)
        if np.max(np.abs(np.subtract(q_b, q_a))) > MOVED_RAD:
            break
        q_a, a = q_b, b
    assert np.max(np.abs(np.subtract(q_b, q_a))) > MOVED_RAD  # the arm moved between frames ...
    moved = int(np.any(a != b, axis=-1).sum())
    assert moved > 200, moved  # ... and so did the picture
    arm = page.evaluate("window.armState")
    assert len(arm["points_cmd_m"]) == 6, arm
    assert len(arm["path_m"]) == 160, {k: v for k, v in arm.items() if k != "path_m"}
    # the planned path starts and ends at home (the station's TCP from the cell file)
    np.testing.assert_allclose(arm["path_m"][0], [0.30, 0.00, 0.42], atol=1e-4)
    np.testing.assert_allclose(arm["path_m"][-1], [0.30, 0.00, 0.42], atol=1e-4)

    api.post("/api/operator/pause", headers=op())
    q_held = still_arm(page)
    c = pixels(page)
    time.sleep(0.8)
    d = pixels(page)
    assert page.evaluate("window.armState.q_rad") == q_held and page.evaluate(
        "window.armState.paused"
    )
    assert int(np.any(c != d, axis=-1).sum()) == 0  # held arm: not one pixel changed
    assert q_held != q_home  # held on its way, not at home

    api.post("/api/operator/resume", headers=op())
    order = wait_for(api, oid, "ready", timeout=120)

    # the replay: the order's plan from its stored flavors, timed by its events
    rep = api.get(f"/api/operator/replay/{oid}", headers=op()).json()
    assert rep["cycle_s"] == pytest.approx(order["cycle_s"], rel=1e-9)
    assert rep["timing"][0] == [0.0, 0.0] and rep["timing"][-1][1] == pytest.approx(rep["cycle_s"])
    assert any(e["kind"] == "status" and e["status"] == "ready" for e in rep["events"])
    np.testing.assert_allclose(rep["points_m"][0][-1], [0.30, 0.00, 0.42], atol=1e-4)
    # the pause shows in the timing: plan time stood still while cycle time went on
    taus = np.array(rep["timing"])
    assert np.all(np.diff(taus[:, 0]) >= 0) and np.all(np.diff(taus[:, 1]) >= -1e-9)
    assert taus[-1, 0] > taus[-1, 1] + 0.3, taus
    page.fill("#replay-id", str(oid))
    page.click("#replay")
    until(page, "document.querySelector('#replay-state').textContent.startsWith('replaying')")
    e1 = pixels(page)
    for _ in range(40):  # the replay stands still where the order was paused: wait it out
        time.sleep(0.25)
        e2 = pixels(page)
        if int(np.any(e1 != e2, axis=-1).sum()) > 200:
            break
    assert int(np.any(e1 != e2, axis=-1).sum()) > 200  # the replayed arm moves
    until(
        page, "document.querySelector('#replay-state').textContent.endsWith('(end)')", timeout_s=120
    )
    page.click("#live")
    assert page.inner_text("#replay-state") == ""
    assert api.get("/api/operator/replay/999", headers=op()).status_code == 404
    assert api.get(f"/api/operator/replay/{oid}").status_code == 401
    assert not page.is_visible("#live")
    assert errors == [], errors
