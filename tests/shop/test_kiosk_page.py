"""The kiosk in a real headless Chromium against a real ``conebot shop`` (real SQLite): a
customer orders by touch on the portrait 1080×1920 screen and finds their number on the pickup
board; the server is killed (the banner), restarted on the same port and database (the page
reconnects and follows the order on without a reload); the operator pauses (the customer is
told); a failed, a cancelled and a stopped shop are told in the customer's words; a walk-away
returns the phone layout to its attract screen (but not while the cone is still to come); an
order placed with the keyboard alone; and axe-core finds nothing serious or critical on the
kiosk, the tracking state and the operator page."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.shop.conftest import TOKEN, ShopServer, op, wait_for
from tests.shop.crashing import TINY
from tests.shop.test_pages import ARGS, _chromium

AXE = Path(__file__).parent / "vendor" / "axe.min.js"
"""axe-core 4.14.1, vendored (see ``vendor/README.md``)."""
BANNER_WITHIN_S = 5.0
"""How soon after the server dies the customer must be told [s]."""
INTERNAL = ("cell", "compact", "tiny", "σ", "sigma", "ssm", "planning")
"""Words of the shop's insides that a customer page never shows."""
MIN_TARGET_PX = 48
"""The smallest touch target [CSS px]."""
AXE_RUN = """async () => {
  const r = await axe.run(document, { resultTypes: ["violations"] });
  return r.violations.map((v) => ({ id: v.id, impact: v.impact, help: v.help,
    nodes: v.nodes.map((n) => n.target.join(" ")) }));
}"""


def axe_serious(page: Any) -> list[dict[str, Any]]:
    """axe-core's serious and critical violations on the page as it is now."""
    if not page.evaluate("typeof axe !== 'undefined'"):
        page.add_script_tag(path=str(AXE))
    found: list[dict[str, Any]] = page.evaluate(AXE_RUN)
    return [v for v in found if v["impact"] in ("serious", "critical")]


def small_targets(page: Any) -> list[str]:
    """Visible buttons and inputs smaller than :data:`MIN_TARGET_PX` either way."""
    small: list[str] = page.evaluate(f"""() => [...document.querySelectorAll("button, input")]
      .filter((b) => b.offsetParent !== null).map((b) => [b, b.getBoundingClientRect()])
      .filter(([b, r]) => r.width < {MIN_TARGET_PX} || r.height < {MIN_TARGET_PX})
      .map(([b, r]) => `${{b.id || b.textContent}} ${{r.width}}x${{r.height}}`)""")
    return small


def fmt_wait(s: float) -> str:
    """A wait as the kiosk says it (``fmtWait`` in ``common.js``)."""
    return f"about {max(1, round(s))} s" if s < 60 else f"about {round(s / 60)} min"


def internal_words(page: Any) -> list[str]:
    """The words of :data:`INTERNAL` in what the customer can read."""
    text = str(page.evaluate("document.body.innerText")).lower()
    return [w for w in INTERNAL if re.search(rf"\b{w}\b", text)]


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    exe = _chromium()
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=exe, args=ARGS)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="module")
def shop(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ShopServer]:
    srv = ShopServer(tmp_path_factory.mktemp("kiosk") / "shop.sqlite", speed=20, cell=TINY).start()
    try:
        yield srv
    finally:
        srv.stop()


def _touch_page(browser: Any, width: int, height: int) -> Any:
    ctx = browser.new_context(
        viewport={"width": width, "height": height},
        has_touch=True,
        is_mobile=False,
        bypass_csp=True,
    )
    return ctx.new_page()


def test_portrait_order_by_touch_outage_restart_and_pause(tmp_path: Path, browser: Any) -> None:
    srv = ShopServer(tmp_path / "shop.sqlite", speed=20, cell=TINY).start()
    try:
        _portrait(browser, srv)
    finally:
        srv.stop()


def _portrait(browser: Any, srv: ShopServer) -> None:
    api = httpx.Client(base_url=srv.url, timeout=10)
    page = _touch_page(browser, 1080, 1920)
    page.goto(srv.url + "/")
    page.wait_for_selector("#menu .flavor", state="attached")
    # the attract screen fills the portrait screen in large text, with no internal words
    box = page.locator("#attract").bounding_box()
    assert box["height"] > 0.5 * 1920 and box["width"] > 0.9 * 1080, box
    assert page.eval_on_selector("body", "b => parseFloat(getComputedStyle(b).fontSize)") >= 30
    assert page.inner_text("header") == "conebot soft serve"
    assert internal_words(page) == []
    assert axe_serious(page) == []
    page.evaluate("window.sameLoad = 1")  # gone if the page ever reloads
    # an order by touch
    page.tap("#start")
    page.tap("button.flavor[data-flavor=vanilla]")
    page.tap("button.flavor[data-flavor=mango]")
    assert page.locator("#picked li").all_inner_texts() == ["vanilla", "mango"]
    assert small_targets(page) == []
    page.tap("#order")
    page.wait_for_selector("#track:not(.hidden)")
    number = int(page.inner_text("#number"))
    assert api.get(f"/api/orders/{number}").json()["flavors"] == ["vanilla", "mango"]
    assert axe_serious(page) == []  # the tracking state
    page.wait_for_selector("#status[data-status=ready]", timeout=60_000)
    assert page.inner_text("#status") == "Ready — collect your cone here"
    page.wait_for_selector("#ready li[data-mine='1']")
    assert page.locator("#ready li").all_inner_texts() == [str(number)]
    assert api.get("/api/board").json()["ready"] == [number]
    assert internal_words(page) == []

    # the operator pauses: the customer is told, and a new order waits its turn
    assert api.post("/api/operator/pause", headers=op()).json()["paused"] is True
    page.wait_for_selector("#shopnote[data-shop=paused]:not(.hidden)", timeout=5_000)
    assert "paused" in page.inner_text("#shopnote")
    page.tap("#again")
    page.tap("button.flavor[data-flavor=chocolate]")
    quote = api.get("/api/wait", params={"flavors": "chocolate"}).json()  # steady: paused
    page.wait_for_selector("#quote:not(:empty)")
    assert page.inner_text("#quote") == f"Ready in {fmt_wait(quote['estimated_ready_s'])}"
    page.tap("#order")
    page.wait_for_selector("#status[data-status=queued]")
    second = int(page.inner_text("#number"))
    view = api.get(f"/api/orders/{second}").json()
    assert second == number + 1 and view["status"] == "queued" and view["position"] == 0
    assert page.inner_text("#status") == "In the queue"
    assert page.inner_text("#step") == "You're next"
    assert page.inner_text("#wait") == "The shop is paused for a moment; you keep your place."

    # the server dies: the banner within 5 s
    srv.kill()
    t0 = time.monotonic()
    page.wait_for_selector("#offline:not(.hidden)", timeout=BANNER_WITHIN_S * 1000)
    assert time.monotonic() - t0 < BANNER_WITHIN_S
    assert "can't reach the shop" in page.inner_text("#offline")
    assert not page.is_visible("#shopnote")  # "paused" is not known any more
    after = page.eval_on_selector("#h-board", "h => getComputedStyle(h, '::after').content")
    assert after == '" (last known)"'  # the board as it was
    # back on the same port and database: reconnected, the true state, the stream resumed
    srv.start(port=srv.port)
    page.wait_for_selector("#offline", state="hidden", timeout=15_000)
    assert page.inner_text("#status") == "In the queue"  # still paused across the restart
    assert api.post("/api/operator/resume", headers=op()).json()["paused"] is False
    page.wait_for_selector("#shopnote", state="hidden", timeout=10_000)
    page.wait_for_selector("#status[data-status=ready]", timeout=60_000)  # via the new stream
    assert wait_for(api, second, "ready")["id"] == second
    page.wait_for_selector(f"#ready li[data-mine='1']:text-is('{second}')")
    assert page.locator("#ready li").all_inner_texts() == [str(number), str(second)]
    assert page.evaluate("window.sameLoad") == 1 and page.evaluate("window.errors") == []
    page.context.close()


def test_phone_walk_away_returns_to_the_attract_screen(shop: ShopServer, browser: Any) -> None:
    page = _touch_page(browser, 390, 844)
    page.goto(shop.url + "/?idle=1.5")
    page.wait_for_selector("#menu .flavor", state="attached")
    page.tap("#start")
    page.tap("button.flavor[data-flavor=vanilla]")
    page.fill("#name", "Ann")
    assert page.is_visible("#choose") and not page.is_visible("#attract")
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    assert small_targets(page) == []
    assert axe_serious(page) == []  # the choosing state
    t0 = time.monotonic()
    page.wait_for_selector("#attract:not(.hidden)", timeout=10_000)
    assert time.monotonic() - t0 >= 1.0  # not before the walk-away timeout
    page.tap("#start")  # a new customer starts from nothing
    assert page.locator("#picked li").count() == 0 and page.input_value("#name") == ""
    assert page.is_disabled("#order")
    # not while their cone is still to come: paused, the order waits and so does the screen
    api = httpx.Client(base_url=shop.url, timeout=10)
    api.post("/api/operator/pause", headers=op())
    try:
        page.tap("button.flavor[data-flavor=mango]")
        page.tap("#order")
        page.wait_for_selector("#status[data-status=queued]")
        number = int(page.inner_text("#number"))
        time.sleep(2.5)
        assert page.is_visible("#track") and page.inner_text("#number") == str(number)
        assert small_targets(page) == []
    finally:
        api.post("/api/operator/resume", headers=op())
    assert wait_for(api, number, "ready")["id"] == number
    page.wait_for_selector("#attract:not(.hidden)", timeout=10_000)  # ready: now it resets
    page.wait_for_selector(f"#ready li:text-is('{number}')", timeout=5_000)  # on the board
    assert page.inner_text("#number") == ""
    page.context.close()


def _tab_to(page: Any, selector: str) -> None:
    for _ in range(40):
        page.keyboard.press("Tab")
        if page.evaluate(f"document.activeElement.matches({selector!r})"):
            return
    raise AssertionError(f"Tab never reached {selector}")


def test_an_order_with_the_keyboard_alone(shop: ShopServer, browser: Any) -> None:
    ctx = browser.new_context(viewport={"width": 1080, "height": 1920}, bypass_csp=True)
    page = ctx.new_page()
    page.goto(shop.url + "/")
    page.wait_for_selector("#menu .flavor", state="attached")
    _tab_to(page, "#start")
    page.keyboard.press("Enter")
    _tab_to(page, "button.flavor[data-flavor=vanilla]")
    page.keyboard.press("Enter")
    _tab_to(page, "button.flavor[data-flavor=chocolate]")
    page.keyboard.press("Space")
    _tab_to(page, "#name")
    page.keyboard.type("Kim")
    _tab_to(page, "#order")
    assert page.evaluate("getComputedStyle(document.activeElement).outlineStyle") == "solid"
    page.keyboard.press("Enter")
    page.wait_for_selector("#track:not(.hidden)")
    number = int(page.inner_text("#number"))
    o = api_order(shop, number)
    assert o["flavors"] == ["vanilla", "chocolate"] and o["name"] == "Kim"
    assert page.inner_text("#for") == "for Kim"
    ctx.close()


def api_order(shop: ShopServer, order_id: int) -> dict[str, Any]:
    """The order as the API tells it."""
    o: dict[str, Any] = httpx.get(f"{shop.url}/api/orders/{order_id}", timeout=10).json()
    return o


def test_the_operator_page_has_no_serious_axe_findings(shop: ShopServer, browser: Any) -> None:
    httpx.post(shop.url + "/api/orders", json={"flavors": ["mango"]}, timeout=10)
    for width, height in ((390, 844), (1280, 900)):
        ctx = browser.new_context(viewport={"width": width, "height": height}, bypass_csp=True)
        page = ctx.new_page()
        page.goto(shop.url + "/operator")
        assert axe_serious(page) == []  # the sign-in
        page.fill("#token", TOKEN)
        page.click("#signin")
        page.wait_for_selector("#panel:not(.hidden)")
        page.wait_for_selector("#charts svg")
        page.wait_for_selector("#log li")
        assert axe_serious(page) == []  # the panel
        ctx.close()


def test_failed_cancelled_and_stopped_in_customer_words(tmp_path: Path, browser: Any) -> None:
    srv = ShopServer(tmp_path / "shop.sqlite", speed=1, cell=TINY).start()  # slow: catch it
    try:
        api = httpx.Client(base_url=srv.url, timeout=10)
        page = _touch_page(browser, 390, 844)
        page.goto(srv.url + "/")
        page.tap("#start")
        page.tap("button.flavor[data-flavor=vanilla]")
        page.tap("#order")
        page.wait_for_selector("#status[data-status=preparing]", timeout=30_000)
        number = int(page.inner_text("#number"))
        assert page.inner_text("#status") == "Being made now"
        page.wait_for_function(
            "['Taking a cone', 'Adding vanilla (1 of 1)'].includes("
            "document.querySelector('#step').textContent)"
        )
        # an emergency stop: the cone fails, the shop is stopped, no new orders
        api.post("/api/operator/estop", headers=op())
        page.wait_for_selector("#status[data-status=failed]", timeout=10_000)
        assert api.get(f"/api/orders/{number}").json()["status"] == "failed"
        assert page.inner_text("#status") == "Sorry — we couldn't make your cone"
        assert page.inner_text("#step") == (
            "Please ask a member of staff; they will sort it out for you."
        )
        page.wait_for_selector("#shopnote[data-shop=stopped]:not(.hidden)", timeout=5_000)
        assert "stopped" in page.inner_text("#shopnote")
        page.tap("#again")
        page.tap("button.flavor[data-flavor=mango]")
        assert page.is_disabled("#order")
        assert internal_words(page) == []
        # the operator resumes while paused: a queued order, then cancelled by the staff
        api.post("/api/operator/resume", headers=op())
        api.post("/api/operator/pause", headers=op())
        page.wait_for_selector("#shopnote[data-shop=paused]", timeout=10_000)
        page.tap("#order")
        page.wait_for_selector("#status[data-status=queued]")
        second = int(page.inner_text("#number"))
        assert api.post(f"/api/orders/{second}/cancel", headers=op()).status_code == 200
        page.wait_for_selector("#status[data-status=cancelled]", timeout=10_000)
        assert page.inner_text("#status") == "Your order was cancelled"
        assert "ask a member of staff" in page.inner_text("#step")
        assert axe_serious(page) == []
        page.context.close()
    finally:
        srv.stop()
