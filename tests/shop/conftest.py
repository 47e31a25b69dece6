"""A real shop: ``conebot shop`` in a uvicorn subprocess on 127.0.0.1 with a real SQLite file."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")
httpx = pytest.importorskip("httpx")

TOKEN = "test-operator-token"
SRC = Path(__file__).parents[2] / "src"
START_TIMEOUT_S = 60.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class ShopServer:
    """``python -m conebot.cli shop`` on a free port; :meth:`kill` sends SIGKILL."""

    def __init__(
        self, db: Path, *, speed: float = 50.0, cell: str = "compact", extra: tuple[str, ...] = ()
    ) -> None:
        self.db, self.speed, self.cell, self.extra = db, speed, cell, extra
        self.port = 0
        self.proc: subprocess.Popen[bytes] | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, wait: bool = True, port: int | None = None) -> ShopServer:
        """Start on ``port`` (a restart on the same one after :meth:`kill`), else a free one."""
        self.port = port or free_port()
        env = {
            **os.environ,
            "CONEBOT_SHOP_TOKEN": TOKEN,
            "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")]),
        }
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "conebot.cli",
                "shop",
                "--cell",
                self.cell,
                "--db",
                str(self.db),
                "--port",
                str(self.port),
                "--speed",
                str(self.speed),
                *self.extra,
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        if wait:
            self.wait_ready()
        return self

    def wait_ready(self) -> None:
        assert self.proc is not None
        t0 = time.monotonic()
        while time.monotonic() - t0 < START_TIMEOUT_S:
            if self.proc.poll() is not None:
                err = self.proc.stderr.read().decode() if self.proc.stderr else ""
                raise AssertionError(f"shop exited {self.proc.returncode}: {err[-2000:]}")
            try:
                if httpx.get(self.url + "/api/health", timeout=1.0).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            time.sleep(0.05)
        raise AssertionError("shop did not start")

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=30)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture
def shop_server(tmp_path: Path) -> Iterator[ShopServer]:
    srv = ShopServer(tmp_path / "shop.sqlite").start()
    try:
        yield srv
    finally:
        srv.stop()


def op() -> dict[str, str]:
    """The operator's header."""
    return {"Authorization": f"Bearer {TOKEN}"}


def wait_for(client: httpx.Client, order_id: int, status: str, timeout: float = 60.0) -> dict:  # type: ignore[type-arg]
    """Poll an order until it has ``status``; fail on a terminal other status."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        o = client.get(f"/api/orders/{order_id}").json()
        if o["status"] == status:
            return o  # type: ignore[no-any-return]
        if o["status"] in ("failed", "cancelled", "interrupted") and status != o["status"]:
            raise AssertionError(f"order {order_id} is {o['status']}: {o['reason']}")
        time.sleep(0.05)
    raise AssertionError(f"order {order_id} did not become {status}")
