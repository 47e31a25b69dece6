"""The operator page on a phone (390 px) and a desk, in a real headless Chromium against a
real ``conebot shop``: no horizontal overflow, Stop and Emergency stop red and told apart,
Stop asks first, the event log in words with its JSON one click away and its filters, and
today's hourly chart drawn from the orders the API reports."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

import httpx

from conebot.shop.hourly import hours_of
from conebot.shop.orders import Order
from tests.shop.conftest import TOKEN, ShopServer, op, wait_for
from tests.shop.crashing import TINY
from tests.shop.test_pages import in_chromium
from tests.shop.test_view3d import until


def rgb(css: str) -> tuple[int, ...]:
    """``rgb(r, g, b)`` as the browser computes a colour."""
    return tuple(int(x) for x in re.findall(r"\d+", css)[:3])


def test_operator_page_on_a_phone(tmp_path: Path) -> None:
    in_chromium(
        ShopServer(tmp_path / "shop.sqlite", speed=20, cell=TINY).start(wait=False), _scenario
    )


def _scenario(browser, srv: ShopServer) -> None:  # type: ignore[no-untyped-def]
    api = httpx.Client(base_url=srv.url, timeout=30)
    ids = [
        api.post("/api/orders", json={"flavors": [f]}).json()["id"] for f in ("vanilla", "mango")
    ]
    for i in ids:
        wait_for(api, i, "ready", timeout=120)
    page = browser.new_page(viewport={"width": 390, "height": 844})
    page.goto(srv.url + "/operator")
    page.fill("#token", TOKEN)
    page.click("#signin")
    page.wait_for_selector("#panel:not(.hidden)")
    page.locator("#log li", has_text="ready to collect").first.wait_for()
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    # every queue button inside its card, none cut off in a scrolled box (as they were)
    page.wait_for_selector("#queue button")
    edges = page.evaluate(
        "[...document.querySelectorAll('#queue button')].map(b => "
        "[b.getBoundingClientRect().right, "
        "b.closest('section').getBoundingClientRect().right])"
    )
    assert len(edges) >= 2 and all(b <= card for b, card in edges), edges

    # Stop and Emergency stop: both red, not alike; Stop asks, and "no" changes nothing
    stop = page.eval_on_selector("#stop", "b => getComputedStyle(b).backgroundColor")
    estop = page.eval_on_selector(
        "#estop", "b => [getComputedStyle(b).backgroundColor, getComputedStyle(b).borderTopColor]"
    )
    for c in (rgb(stop), rgb(estop[0])):
        assert c[0] >= 130 and c[1] <= 40 and c[2] <= 60, c  # red
    assert rgb(estop[0]) != rgb(stop) and rgb(estop[1])[:2] == (255, 212)  # the yellow ring
    asked: list[str] = []

    def dismiss(d):  # type: ignore[no-untyped-def]
        asked.append(d.message)
        d.dismiss()

    page.once("dialog", dismiss)
    page.click("#stop")
    time.sleep(0.5)
    assert asked and "Stop the arm" in asked[0]
    assert api.get("/api/operator/stats", headers=op()).json()["paused"] is False
    assert not any(
        e["kind"] == "arm" and e.get("event") == "stopping"
        for e in api.get("/api/operator/events", headers=op()).json()["events"]
    )

    # the log in words; the JSON under one click is the API's event
    line = page.locator("#log li", has_text=f"#{ids[1]} ready to collect").first
    line.locator("summary").click()
    shown = json.loads(line.locator("pre").inner_text())
    evs = api.get(f"/api/operator/events?order_id={ids[1]}", headers=op()).json()["events"]
    assert shown in evs and shown["status"] == "ready"
    assert api.get("/api/operator/events").status_code == 401
    # filters: one order, then one kind
    page.fill("#log-order", str(ids[0]))
    until(
        page,
        f"[...document.querySelectorAll('#log li')].every(li => li.dataset.order === '{ids[0]}')",
    )
    n = page.locator("#log li").count()
    assert (
        n
        == len(api.get(f"/api/operator/events?order_id={ids[0]}", headers=op()).json()["events"])
        > 3
    )
    page.select_option("#log-kind", "status")
    status = api.get(f"/api/operator/events?order_id={ids[0]}&kind=status", headers=op())
    want = status.json()["events"]
    until(page, f"document.querySelectorAll('#log li').length === {len(want)}")
    assert page.locator("#log li[data-kind=status]").count() == len(want)
    texts = page.locator("#log li .says").all_inner_texts()
    assert any(t.endswith(f"#{ids[0]} ordered, waiting in the queue") for t in texts), texts
    # an operator's setting in words too (it was a bare "operator:")
    assert api.post("/api/operator/pause", headers=op()).status_code == 200
    page.fill("#log-order", "")
    page.select_option("#log-kind", "operator")
    until(
        page,
        "[...document.querySelectorAll('#log li .says')].some(s => "
        "s.textContent.endsWith('operator: queue paused'))",
    )
    assert api.post("/api/operator/resume", headers=op()).status_code == 200

    # the chart: an hour's bar is the orders that became ready in it (their times from the API)
    orders = [
        Order(
            **{
                k: (tuple(v) if k == "flavors" else v)
                for k, v in o.items()
                if k in Order.__dataclass_fields__
            }
        )
        for o in (api.get(f"/api/orders/{i}").json() for i in ids)
    ]
    got = api.get("/api/operator/hourly", headers=op()).json()["hours"]
    rows = hours_of(orders, time.time())
    assert sum(r["served"] for r in rows) == 2  # (one hour, or two across an hour's turn)
    assert [r["served"] for r in got] == [r["served"] for r in rows]
    page.wait_for_selector("#charts svg")
    assert page.locator("#charts figure").count() == 3
    label = page.eval_on_selector("#charts svg", "s => s.getAttribute('aria-label')")
    assert label.endswith(f"{rows[-1]['hour']}h {rows[-1]['served']:.1f}"), label
