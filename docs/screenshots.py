"""Regenerate the pictures of the shop's pages at the widths they are made for.

A real ``conebot shop`` (the tests' tiny cell, fast) on a fresh SQLite file in a temporary
folder, driven by headless Chromium (Debian's, through playwright): the kiosk at portrait
1080×1920 and on a 390×844 phone (its attract screen, a cone being chosen, an order being
tracked next to the pickup board; paused and with the server gone), and the operator page
at 390 px and on a desk (1280 px).

Run from the repository root::

    PYTHONPATH=src python docs/screenshots.py [OUT]

``OUT`` defaults to ``docs/_static/screens``; the names are ``PAGE-WIDTHxHEIGHT-STATE.png``.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path

import httpx
from playwright.sync_api import Browser, Page, sync_playwright

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from tests.shop.conftest import TOKEN, ShopServer, op, wait_for  # noqa: E402
from tests.shop.crashing import TINY  # noqa: E402
from tests.shop.test_pages import ARGS  # noqa: E402

KIOSK_SIZES = ((1080, 1920), (390, 844))
"""The kiosk's portrait screen and a phone [CSS px]."""
OPERATOR_SIZES = ((390, 844), (1280, 900))
"""The operator's phone and desk [CSS px]."""
SPEED = 20.0
"""How much faster than real time the arm runs for the pictures."""


def _kiosk(browser: Browser, srv: ShopServer, size: tuple[int, int], out: Path) -> None:
    w, h = size
    page = browser.new_page(viewport={"width": w, "height": h}, has_touch=True)
    page.goto(srv.url + "/")
    page.wait_for_selector("#ready li")
    page.screenshot(path=str(out / f"kiosk-{w}x{h}-attract.png"))
    page.tap("#start")
    for f in ("vanilla", "mango"):
        page.tap(f"button.flavor[data-flavor='{f}']")
    page.wait_for_selector("#quote:not(:empty)")
    page.screenshot(path=str(out / f"kiosk-{w}x{h}-choose.png"))
    page.tap("#order")
    page.wait_for_selector("#status[data-status=queued], #status[data-status=preparing]")
    page.screenshot(path=str(out / f"kiosk-{w}x{h}-tracking.png"))
    page.wait_for_selector("#status[data-status=ready]", timeout=120_000)
    page.screenshot(path=str(out / f"kiosk-{w}x{h}-ready.png"))
    page.close()


def _operator(browser: Browser, srv: ShopServer, size: tuple[int, int], out: Path) -> None:
    w, h = size
    page: Page = browser.new_page(viewport={"width": w, "height": h})
    page.goto(srv.url + "/operator")
    page.fill("#token", TOKEN)
    page.click("#signin")
    page.wait_for_selector("#panel:not(.hidden)")
    page.wait_for_selector("#charts svg")
    time.sleep(1.0)  # the 3-D view's first frames
    page.screenshot(path=str(out / f"operator-{w}x{h}.png"), full_page=True)
    page.close()


def _outage(browser: Browser, srv: ShopServer, out: Path) -> None:
    """The phone kiosk while the shop is paused, then with the server gone (it is killed)."""
    page = browser.new_page(viewport={"width": 390, "height": 844}, has_touch=True)
    page.goto(srv.url + "/")
    page.wait_for_selector("#shopnote[data-shop=paused]:not(.hidden)")
    page.screenshot(path=str(out / "kiosk-390x844-paused.png"))
    srv.kill()
    page.wait_for_selector("#offline:not(.hidden)")
    page.screenshot(path=str(out / "kiosk-390x844-offline.png"))
    page.close()


def main(out: Path) -> None:
    """Start a shop, take every picture into ``out``, stop the shop."""
    out.mkdir(parents=True, exist_ok=True)
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        raise SystemExit("screenshots.py needs Debian's chromium")
    with tempfile.TemporaryDirectory() as tmp:
        srv = ShopServer(Path(tmp) / "shop.sqlite", speed=SPEED, cell=TINY).start()
        try:
            api = httpx.Client(base_url=srv.url, timeout=30)
            first = api.post("/api/orders", json={"flavors": ["chocolate"]}).json()["id"]
            wait_for(api, first, "ready", timeout=120)  # so the board has a number on it
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=exe, args=ARGS)
                try:
                    for size in KIOSK_SIZES:
                        _kiosk(browser, srv, size, out)
                    api.post("/api/operator/pause", headers=op())
                    api.post("/api/orders", json={"flavors": ["vanilla", "vanilla"]})
                    for size in OPERATOR_SIZES:
                        _operator(browser, srv, size, out)
                    _outage(browser, srv, out)
                finally:
                    browser.close()
        finally:
            srv.stop()
    for png in sorted(out.glob("*.png")):
        print(
            f"{png.relative_to(ROOT) if png.is_relative_to(ROOT) else png}  "
            f"{png.stat().st_size // 1024} KiB"
        )


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "_static" / "screens")
