"""HTTP helpers of the shop that need no framework: the body-size limit, strict JSON."""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable
from typing import Any

from conebot.errors import InputError

MAX_BODY_BYTES = 16_384
"""Largest request body [bytes]; a bigger one is 413 before it is read."""

ASGIApp = Callable[[dict[str, Any], Callable[[], Awaitable[Any]],
                    Callable[[dict[str, Any]], Awaitable[None]]], Awaitable[None]]  # fmt: skip


class BodyLimit:
    """ASGI middleware: 413 for a body over ``limit`` bytes (declared or streamed)."""

    def __init__(self, app: ASGIApp, limit: int = MAX_BODY_BYTES) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope: dict[str, Any], receive: Callable[[], Awaitable[Any]],
                       send: Callable[[dict[str, Any]], Awaitable[None]]) -> None:  # fmt: skip
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        length = dict(scope.get("headers", [])).get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > self.limit):
            await _too_large(send, self.limit, length.decode("latin-1"))
            return
        seen = 0

        async def counted() -> Any:
            nonlocal seen
            msg = await receive()
            seen += len(msg.get("body", b""))
            if seen > self.limit:
                raise _TooLargeError
            return msg

        try:
            await self.app(scope, counted, send)
        except _TooLargeError:
            await _too_large(send, self.limit, str(seen))


class _TooLargeError(Exception):
    pass


async def _too_large(send: Callable[[dict[str, Any]], Awaitable[None]], limit: int,
                     got: str) -> None:  # fmt: skip
    body = json.dumps({"error": f"request body = {got} bytes is too large; allowed: at most "
                                f"{limit} bytes", "field": "body", "value": got,
                       "allowed": f"≤ {limit} bytes"}).encode()  # fmt: skip
    await send({"type": "http.response.start", "status": 413,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})  # fmt: skip
    await send({"type": "http.response.body", "body": body})


def jsonable(v: Any) -> Any:
    """Strict JSON: NaN and ±inf become null (also inside lists and objects)."""
    if isinstance(v, float):
        return v if v == v and abs(v) != float("inf") else None
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [jsonable(x) for x in v]
    return v


def json_object(value: Any, field: str, fields: tuple[str, ...], shape: str,
                where: str) -> dict[str, Any]:  # fmt: skip
    """``value`` as a JSON object holding only ``fields``, else an :class:`InputError` naming
    ``field`` (``"body"``: the request body itself) or the first unknown key in it."""
    if not isinstance(value, dict):
        raise InputError.invalid(field, value, shape, where)
    extra = sorted(set(value) - set(fields))
    if extra:
        name = extra[0] if field == "body" else f"{field}.{extra[0]}"
        raise InputError.invalid(name, value[extra[0]], ", ".join(fields), where)
    return value
