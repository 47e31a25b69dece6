"""What every API route shares: strict JSON bodies, one error shape, no request left unanswered.

* A body is read as strict JSON whatever its ``Content-Type`` (:class:`JsonRoute`): not JSON at
  all (not UTF-8, a syntax error, ``NaN``, nested over 64 deep) is **400**; JSON that breaks a
  model's rule (a type, a range, an unknown field, a lone surrogate) is **422**, like a bad
  query, path or header parameter, naming the field, the value as posted and what is allowed.
* Every refusal has the shape of :class:`~conebot.shop.views.ErrorReply`, ``{"error",
  "field", "value", "allowed"}`` (:func:`error_reply`), the framework's own 404 and 405 too.
* :class:`LastResort` answers a JSON 500 for an exception no handler expected and keeps the
  connection open; it is a defence: inputs are validated so that none reaches it (the fuzz
  test in ``tests/shop/test_api_fuzz.py`` holds the API to that).
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable, Coroutine
from typing import Annotated, Any

from fastapi import FastAPI, Path, Query, Request
from fastapi.dependencies.utils import get_flat_params
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from fastapi.routing import APIRoute
from pydantic import BaseModel, BeforeValidator
from starlette.exceptions import HTTPException
from starlette.requests import ClientDisconnect
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from conebot.errors import InputError
from conebot.shop.models import MAX_ID, decimal_digits, echo, input_error
from conebot.shop.orders import IdempotencyConflictError, Order
from conebot.shop.views import ErrorReply
from conebot.shop.web import MalformedJsonError, jsonable, parse_json

log = logging.getLogger("conebot.shop")

OrderId = Annotated[
    int,
    Path(ge=1, le=MAX_ID, description="an order id, 1 to 2^63 − 1"),
    BeforeValidator(decimal_digits),
]
EventId = Annotated[
    int,
    Query(ge=0, le=MAX_ID, description="an event id, 0 to 2^63 − 1 (0: the last 100 lines)"),
    BeforeValidator(decimal_digits),
]
OptionalOrderId = Annotated[
    int | None,
    Query(ge=1, le=MAX_ID, description="an order id, 1 to 2^63 − 1"),
    BeforeValidator(decimal_digits),
]
"""Ids in paths and query strings (the validator after the parameter: before it, FastAPI
writes ``ge``/``le`` into the schema instead of ``minimum``/``maximum``)."""
ERRORS: dict[int | str, dict[str, Any]] = {
    413: {"model": ErrorReply, "description": "the body is over 16384 bytes"},
    422: {"model": ErrorReply, "description": "a field, parameter or header is invalid"},
}
"""The refusals every route may answer (in ``/openapi.json``)."""
NOT_JSON: dict[int | str, dict[str, Any]] = {
    400: {"model": ErrorReply, "description": "the body is not JSON"}
}
NOT_FOUND: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorReply, "description": "no order has this id"}
}
OPERATOR: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorReply, "description": "missing or wrong bearer token"}
}


class SafeJSONResponse(JSONResponse):
    """Strict JSON (NaN and ±inf as null) that always encodes: a lone surrogate becomes its
    ``\\ud800`` escape instead of an exception."""

    def render(self, content: Any) -> bytes:
        """The body: compact JSON, UTF-8."""
        text = json.dumps(
            jsonable(content), ensure_ascii=False, allow_nan=False, separators=(",", ":")
        )
        return text.encode("utf-8", "backslashreplace")


def error_reply(
    status: int,
    message: str,
    field: str = "",
    value: Any = None,
    allowed: str = "",
    headers: dict[str, str] | None = None,
) -> Response:
    """An :class:`~conebot.shop.views.ErrorReply` with this status (the value shown safely:
    see :func:`~conebot.shop.models.echo`)."""
    body = {
        "error": _text(message),
        "field": _text(field),
        "value": echo(value),
        "allowed": _text(allowed),
    }
    return SafeJSONResponse(body, status_code=status, headers=headers)


def _text(s: str) -> str:
    """``s`` as valid UTF-8 (a lone surrogate as its ``\\ud800`` text)."""
    return s.encode("utf-8", "backslashreplace").decode("utf-8")


def _where(request: Request) -> str:
    return f"{request.method} {echo(request.url.path)}"


class JsonRoute(APIRoute):
    """An API route: its body strict JSON whatever the ``Content-Type`` (else 400), its
    validation errors conebot's :class:`~conebot.errors.InputError` (422)."""

    def get_route_handler(self) -> Callable[[Request], Coroutine[Any, Any, Response]]:
        """FastAPI's handler behind the strict body read and the error translation."""
        handler = super().get_route_handler()
        where = f"{'/'.join(sorted(self.methods or ()))} {self.path}"
        t = self.body_field.field_info.annotation if self.body_field is not None else None
        body = t if isinstance(t, type) and issubclass(t, BaseModel) else None
        params = {f.alias.lower(): f.field_info for f in get_flat_params(self.dependant)}

        async def route(request: Request) -> Response:
            if self.body_field is not None:
                parse_json(await request.body(), where)  # FastAPI reads it again, the same
                headers = [(k, v) for k, v in request.scope["headers"] if k != b"content-type"]
                request.scope["headers"] = [*headers, (b"content-type", b"application/json")]
            try:
                return await handler(request)
            except RequestValidationError as exc:
                raise input_error(exc.errors(), where, body, params) from None

        return route


class NotFoundError(Exception):
    """No order has this id (404)."""

    def __init__(self, order_id: int) -> None:
        super().__init__(f"order_id = {order_id} is not an order; allowed: an existing order id")
        self.order_id = order_id


class UnauthorizedError(Exception):
    """An operator endpoint without the right bearer token (401)."""


def order_or_404(get: Callable[[int], Order | None], order_id: int) -> Order:
    """The order ``get(order_id)`` returns, or :class:`NotFoundError`."""
    o = get(order_id)
    if o is None:
        raise NotFoundError(order_id)
    return o


def install_error_replies(app: FastAPI) -> None:
    """Give every refusal the :class:`~conebot.shop.views.ErrorReply` shape, and
    :class:`LastResort` the rest."""

    @app.exception_handler(MalformedJsonError)
    async def _not_json(request: Request, exc: MalformedJsonError) -> Response:
        return error_reply(400, str(exc), exc.name, exc.value, exc.allowed)

    @app.exception_handler(InputError)
    async def _bad_input(request: Request, exc: InputError) -> Response:
        return error_reply(422, str(exc), exc.name, exc.value, exc.allowed)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, exc: RequestValidationError) -> Response:
        err = input_error(exc.errors(), _where(request))
        return error_reply(422, str(err), err.name, err.value, err.allowed)

    @app.exception_handler(IdempotencyConflictError)
    async def _conflict(request: Request, exc: IdempotencyConflictError) -> Response:
        return error_reply(409, str(exc), "Idempotency-Key", None, "a new key for a new order")

    @app.exception_handler(UnauthorizedError)
    async def _unauthorized(request: Request, exc: UnauthorizedError) -> Response:
        return error_reply(
            401,
            "operator endpoint: missing or wrong bearer token",
            "Authorization",
            None,
            "Bearer <operator token>",
            {"WWW-Authenticate": "Bearer"},
        )

    @app.exception_handler(NotFoundError)
    async def _missing(request: Request, exc: NotFoundError) -> Response:
        return error_reply(404, str(exc), "order_id", exc.order_id, "an existing order id")

    @app.exception_handler(HTTPException)
    async def _http(request: Request, exc: HTTPException) -> Response:
        if exc.status_code == 404:
            return error_reply(
                404,
                f"{_where(request)} is not an endpoint; allowed: see /docs",
                "path",
                request.url.path,
                "see /docs",
            )
        if exc.status_code == 405:
            allow = (exc.headers or {}).get("Allow", "")
            return error_reply(
                405,
                f"{_where(request)}: the method is not allowed; allowed: {allow}",
                "method",
                request.method,
                allow,
                dict(exc.headers or {}),
            )
        return error_reply(exc.status_code, str(exc.detail), "", None, "", dict(exc.headers or {}))

    app.add_middleware(LastResort)  # type: ignore[arg-type]


class LastResort:
    """ASGI middleware: an exception before the answer began is logged and answered with a
    JSON 500 (the connection stays open); one after it began is re-raised (the answer is
    cut short: the server closes the connection); a client that left is not answered."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        """Serve ``scope``; answer 500 for an unexpected exception (see the class)."""
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def watched(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await self.app(scope, receive, watched)
        except ClientDisconnect:  # the client left before its body arrived: nobody to answer
            return
        except Exception as exc:
            log.exception("%s %s", scope.get("method"), echo(scope.get("path")))
            if started:
                raise
            name = type(exc).__name__
            reply = error_reply(
                500,
                f"internal error ({name}, logged): the request was not carried out",
                "",
                None,
                "",
            )
            await reply(scope, receive, send)
