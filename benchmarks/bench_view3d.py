"""The operator's 3-D view: frames drawn per second while the arm moves, in headless Chromium
(Debian's, software GL: SwiftShader) against a real ``conebot shop --cell compact --speed 5``.

Usage:  python benchmarks/bench_view3d.py [--orders N] [--json FILE]

The view draws a frame only when something changed (while the arm moves, every animation
frame; not while it dwells or holds); here ``window.view3dEveryFrame`` makes it draw every
animation frame, so the rate is what the page sustains. Reported per order, over the span in
which the measured q changed: frames drawn/s, the mean cost of one ``renderer.render`` [ms]
(the WebGL work alone; 1000 / it is the rate an idle machine could reach) and the machine's
load average (the benchmark shares the cores with everything else that runs). The issue's
goal: at least 20 frames/s.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).parents[1]
sys.path.insert(0, str(ROOT))

import httpx  # noqa: E402

from tests.shop.conftest import TOKEN, ShopServer  # noqa: E402
from tests.shop.test_pages import ARGS  # noqa: E402

VIEWPORT = {"width": 1100, "height": 1000}
"""The operator page's size (its 3-D canvas is then about 1000 × 380 px)."""
SAMPLE_S = 0.2
COUNTERS = (
    "[performance.now(), view3d.rendered, view3d.frames, view3d.renderMs, "
    "JSON.stringify(armState && armState.q_rad), armState && armState.state]"
)


def measure(page, url: str, flavors: list[str]) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """One order: sample the page's counters until it is ready; rates over the moving span."""
    oid = httpx.post(url + "/api/orders", json={"flavors": flavors}, timeout=30).json()["id"]
    samples = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < 180:
        samples.append(page.evaluate(COUNTERS))
        if httpx.get(f"{url}/api/orders/{oid}", timeout=30).json()["status"] == "ready":
            break
        time.sleep(SAMPLE_S)
    moving = [i for i in range(1, len(samples)) if samples[i][4] != samples[i - 1][4]]
    a, b = samples[moving[0] - 1], samples[moving[-1]]
    dt = (b[0] - a[0]) / 1000.0
    return {
        "moving_s": dt,
        "fps": (b[1] - a[1]) / dt,
        "animation_fps": (b[2] - a[2]) / dt,
        "render_ms": (b[3] - a[3]) / max(1, b[1] - a[1]),
        "load_1min": os.getloadavg()[0],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--orders", type=int, default=3)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        sys.exit("bench_view3d: Debian's chromium is not installed")
    from playwright.sync_api import sync_playwright

    rows = []
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        srv = ShopServer(Path(tmp) / "shop.sqlite", speed=5.0, cell="compact").start()
        browser = pw.chromium.launch(executable_path=exe, args=ARGS)
        try:
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(srv.url + "/operator")
            page.fill("#token", TOKEN)
            page.click("#signin")
            page.wait_for_selector("#panel:not(.hidden)")
            page.evaluate("window.view3dEveryFrame = true")
            for i in range(args.orders):
                r = measure(
                    page,
                    srv.url,
                    [["vanilla", "mango", "chocolate"], ["chocolate"], ["mango", "vanilla"]][i % 3],
                )
                rows.append(r)
                print(
                    f"order {i + 1}: {r['fps']:.1f} frames/s drawn while the arm moved "
                    f"{r['moving_s']:.1f} s ({r['render_ms']:.1f} ms per render, "
                    f"load {r['load_1min']:.1f} on {os.cpu_count()} cores)"
                )
        finally:
            browser.close()
            srv.stop()
    out = {"machine": platform.platform(), "cpus": os.cpu_count(), "orders": rows}
    if args.json:
        args.json.write_text(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
