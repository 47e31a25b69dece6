"""The kiosk and operator pages in a real headless Chromium (Debian's), driven by playwright."""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.shop.conftest import TOKEN, ShopServer, op, wait_for
from tests.shop.crashing import TINY

DOCS = Path(__file__).parents[2] / "docs"
"""Where the screenshots go with CONEBOT_UPDATE_DOCS=1 (otherwise into the test's tmp_path, so
a test run leaves the repository as it was)."""
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
EVIL = "<script>window.pwned=1</script>"
EVIL2 = "<img src=x onerror=window.pwned=2>"  # both within the 40-character name limit


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CONEBOT_REQUIRE_CHROMIUM"):
            pytest.fail("chromium is required (CONEBOT_REQUIRE_CHROMIUM) but not installed")
        pytest.skip("Debian's chromium is not installed (.ci/run installs it)")
    return exe


def in_chromium(srv: ShopServer, scenario: Callable[[Any, ShopServer], None]) -> None:
    """Run ``scenario(browser, srv)`` in Debian's headless Chromium against a shop started with
    ``start(wait=False)`` (the browser launches while the shop starts), then stop both."""
    exe = _chromium()
    sync_api = pytest.importorskip("playwright.sync_api")
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=exe, args=ARGS)
            srv.wait_ready()
            try:
                scenario(browser, srv)
            finally:
                browser.close()
    finally:
        srv.stop()


def test_kiosk_and_operator_in_headless_chromium(tmp_path: Path) -> None:
    exe = _chromium()
    sync_api = pytest.importorskip("playwright.sync_api")
    srv = ShopServer(tmp_path / "shop.sqlite", speed=20, cell=TINY).start(wait=False)
    try:
        with sync_api.sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=exe, args=ARGS)  # while it starts
            srv.wait_ready()
            try:
                out = DOCS if os.environ.get("CONEBOT_UPDATE_DOCS") else tmp_path
                _kiosk_then_operator(browser, srv, out)
                for name in ("shop-kiosk-menu.png", "shop-kiosk.png", "shop-operator.png"):
                    assert (out / name).stat().st_size > 10_000
            finally:
                browser.close()
    finally:
        srv.stop()


def _watch(page) -> list[str]:  # type: ignore[no-untyped-def]
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
    page.on(
        "request",
        lambda r: (
            None if r.url.startswith(srv_url[0]) else errors.append(f"off-site request: {r.url}")
        ),
    )
    return errors


srv_url = [""]


def _kiosk_then_operator(browser, srv: ShopServer, out: Path) -> None:  # type: ignore[no-untyped-def]
    srv_url[0] = srv.url
    api = httpx.Client(base_url=srv.url, timeout=10)
    # the customer, on a phone-sized screen, orders vanilla then mango by clicking
    kiosk = browser.new_page(viewport={"width": 390, "height": 844})
    k_err = _watch(kiosk)
    kiosk.goto(srv.url + "/")
    kiosk.click("#start")  # past the attract screen
    kiosk.click("button.flavor[data-flavor=vanilla]")
    kiosk.click("button.flavor[data-flavor=mango]")
    assert kiosk.locator("#picked li").all_inner_texts() == ["vanilla", "mango"]
    assert kiosk.locator("#cone ellipse").count() == 2
    kiosk.fill("#name", EVIL)
    kiosk.screenshot(path=str(out / "shop-kiosk-menu.png"))
    kiosk.click("#order")
    kiosk.wait_for_selector("#track:not(.hidden)")
    number = int(kiosk.inner_text("#number"))
    assert kiosk.inner_text("#for") == "for " + EVIL  # shown as text
    kiosk.wait_for_selector("#status[data-status=ready]", timeout=60_000)
    assert kiosk.inner_text("#status") == "Ready — collect your cone here"
    kiosk.screenshot(path=str(out / "shop-kiosk.png"))
    o = api.get(f"/api/orders/{number}").json()
    assert o["flavors"] == ["vanilla", "mango"] and o["name"] == EVIL
    # the operator signs in (a wrong token first), pauses and resumes
    opage = browser.new_page(viewport={"width": 1100, "height": 1000})
    o_err = _watch(opage)
    opage.goto(srv.url + "/operator")
    opage.fill("#token", "wrong")
    opage.click("#signin")
    opage.wait_for_selector("#login-error:not(:empty)")
    assert opage.is_visible("#login") and not opage.is_visible("#panel")
    opage.fill("#token", TOKEN)
    opage.click("#signin")
    opage.wait_for_selector("#panel:not(.hidden)")
    opage.wait_for_selector(f"#queue tr[data-id='{number}']")
    row = opage.inner_text(f"#queue tr[data-id='{number}']")
    assert EVIL in row  # the name as text in the queue
    opage.click("#pause")
    opage.wait_for_selector("#paused[data-paused='1']")
    assert api.get("/api/operator/stats", headers=op()).json()["paused"] is True
    # while paused a new order waits in the queue
    nxt = api.post("/api/orders", json={"flavors": ["chocolate"], "name": EVIL2}).json()["id"]
    opage.wait_for_selector(f"#queue tr[data-id='{nxt}']")
    assert EVIL2 in opage.inner_text(f"#queue tr[data-id='{nxt}']")
    assert api.get(f"/api/orders/{nxt}").json()["status"] == "queued"
    opage.click("#resume")
    opage.wait_for_selector("#paused[data-paused='0']")
    wait_for(api, nxt, "ready")
    opage.locator(f"#queue tr[data-id='{nxt}']", has_text="ready").wait_for()
    opage.locator("#log li").nth(5).wait_for()
    # the served order's flight recording: fetched with the token, saved under its name
    button = opage.locator(f"#queue tr[data-id='{number}'] button", has_text="Recording")
    with opage.expect_download() as dl:
        button.click()
    assert dl.value.suggested_filename == f"order-{number}.mcap"
    assert Path(dl.value.path()).read_bytes()[:8] == b"\x89MCAP0\r\n"
    opage.screenshot(path=str(out / "shop-operator.png"), full_page=True)
    for page in (kiosk, opage):  # nothing the customer typed ran as markup
        assert page.evaluate("window.pwned === undefined")
        assert page.evaluate("window.errors") == []
        assert page.locator("#queue img, #for img, #for script").count() == 0
    # the one failed request: the wrong token, refused with 401 (the browser logs it)
    assert k_err == [] and [e for e in o_err if "status of 401" not in e] == [], (k_err, o_err)
    assert len(o_err) == 1
