"""HTTP helpers of the shop that need no framework: the body-size limit, strict JSON."""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable
from typing import Any

from conebot.errors import InputError

MAX_BODY_BYTES = 16_384
"""Largest request body [bytes]; a bigger one is 413 before it is read."""

ASGIApp = Callable[
    [dict[str, Any], Callable[[], Awaitable[Any]], Callable[[dict[str, Any]], Awaitable[None]]],
    Awaitable[None],
]


class BodyLimit:
    """ASGI middleware: 413 for a body over ``limit`` bytes (declared or streamed)."""

    def __init__(self, app: ASGIApp, limit: int = MAX_BODY_BYTES) -> None:
        self.app, self.limit = app, limit

    async def __call__(
        self,
        scope: dict[str, Any],
        receive: Callable[[], Awaitable[Any]],
        send: Callable[[dict[str, Any]], Awaitable[None]],
    ) -> None:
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


async def _too_large(
    send: Callable[[dict[str, Any]], Awaitable[None]], limit: int, got: str
) -> None:
    body = json.dumps(
        {
            "error": f"request body = {got} bytes is too large; allowed: at most {limit} bytes",
            "field": "body",
            "value": got,
            "allowed": f"≤ {limit} bytes",
        }
    ).encode()
    await send(
        {
            "type": "http.response.start",
            "status": 413,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


class MalformedJsonError(InputError):
    """A request body that is not JSON at all (RFC 8259): the API answers 400, not 422."""


JSON_ALLOWED = "a JSON document (RFC 8259: UTF-8, no NaN or Infinity, nested at most 64 deep)"
MAX_DEPTH = 64
"""Deepest nesting of arrays and objects a body may have (none of the API's needs 4)."""


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def parse_json(raw: bytes, where: str) -> Any:
    """A request body as strict JSON: UTF-8, no ``NaN``/``Infinity``, at most
    :data:`MAX_DEPTH` deep.

    Args:
        raw: The body as received.
        where: The endpoint ("POST /api/orders"), for the error.

    Raises:
        MalformedJsonError: Not JSON; its value is the start of the body.

    Example:
        >>> parse_json(b'{"flavors": ["vanilla"]}', "POST /api/orders")
        {'flavors': ['vanilla']}
    """
    try:
        text = raw.decode("utf-8")
        if _depth(text) > MAX_DEPTH:
            raise ValueError(f"nested deeper than {MAX_DEPTH}")
        return json.loads(text, parse_constant=_reject_constant)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError and UnicodeDecodeError too
        head = raw[:80].decode("utf-8", "backslashreplace")
        raise MalformedJsonError.invalid(
            "body", head, f"{JSON_ALLOWED} ({exc})", where, why="not JSON"
        ) from None


def _depth(text: str) -> int:
    """How deep a JSON text's arrays and objects nest (brackets in strings do not count)."""
    depth = most = 0
    in_string = escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            most = max(most, depth)
        elif ch in "]}":
            depth -= 1
    return most


def jsonable(v: Any) -> Any:
    """Strict JSON: NaN and ±inf become null (also inside lists and objects)."""
    if isinstance(v, float):
        return v if v == v and abs(v) != float("inf") else None
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [jsonable(x) for x in v]
    return v
