"""The shop API's request bodies, as Pydantic models, and their one validation path.

Every body the API accepts is one of these models (their JSON Schemas are in
``/openapi.json``): the checks a value's type and range allow live here, the ones that need
the shop (flavors on this cell's menu, a frame's time against the server's clock, unique
track ids) in :mod:`conebot.shop.service` and :mod:`conebot.shop.people`. Strings are checked
for valid Unicode (no lone surrogates: every string can be stored and shown), numbers for
finiteness and range. :func:`validated` turns a failed validation into one
:class:`~conebot.errors.InputError` naming the field, the value as posted and what is allowed
(the field's description) — the same error whatever the caller, HTTP or Python.

The responses' models are in :mod:`conebot.shop.views`.
"""

from __future__ import annotations

import json
import math
import types
import unicodedata
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, TypeVar, Union, get_args, get_origin

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
)
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

from conebot.errors import InputError
from conebot.model.cell import MAX_FLAVORS

MAX_ID = 2**63 - 1
"""Largest order or event id (SQLite's INTEGER)."""
MAX_NAME_CHARS = 40
"""Longest customer name."""
MAX_FLAVOR_CHARS = 64
"""Longest flavor name in an order."""
MAX_KEY_CHARS = 200
"""Longest ``Idempotency-Key``."""
MAX_PEOPLE = 50
"""Most people in one frame."""
MAX_COORD_M = 100.0
"""Largest |coordinate| of a person [m]."""
MAX_RADIUS_M = 5.0
"""Largest person radius [m]."""
MAX_ID_CHARS = 64
"""Longest track id."""
MAX_UNIX_S = 1e10
"""Latest timestamp a frame may carry (Unix time, the year 2286) [s]."""
ECHO_CHARS = 200
"""An error echoes at most this much of the value as posted (its JSON text) [characters]."""

M = TypeVar("M", bound=BaseModel)


def _unicode(s: str) -> str:
    """Valid Unicode only: a lone surrogate (``"\\ud800"`` in JSON) cannot be stored as UTF-8."""
    try:
        s.encode("utf-8")
    except UnicodeEncodeError:
        raise PydanticCustomError("string_unicode", "a lone surrogate is not text") from None
    return s


def _no_controls(s: str) -> str:
    if any(unicodedata.category(c).startswith("C") for c in s):
        raise PydanticCustomError("control_characters", "control characters are not allowed")
    return s


def _id_text(v: Any) -> Any:
    """A track id may be posted as an integer: it is the same id as its decimal text."""
    return str(v) if isinstance(v, int) and not isinstance(v, bool) else v


def decimal_digits(v: Any) -> Any:
    """An id in a path or a query string is its decimal digits only (not ``1_0``, ``+1``,
    `` 1`` or ``1.0``, which Pydantic's lax integers would read as 10 and 1)."""
    if isinstance(v, str) and not (v.isascii() and v.isdigit()):
        raise PydanticCustomError("decimal_digits", "only the digits 0 to 9")
    return v


_STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

Text = Annotated[str, AfterValidator(_unicode)]
"""A string that is valid Unicode (every string a model takes is one)."""
Name = Annotated[Text, Field(max_length=MAX_NAME_CHARS), AfterValidator(_no_controls)]
"""A customer's name: at most :data:`MAX_NAME_CHARS`, no control characters."""
Flavor = Annotated[Text, Field(min_length=1, max_length=MAX_FLAVOR_CHARS)]
"""A flavor as posted (the menu check is the service's)."""
Coordinate = Annotated[float, Field(ge=-MAX_COORD_M, le=MAX_COORD_M)]
"""One coordinate of a person [m], |x| ≤ :data:`MAX_COORD_M`."""
TrackId = Annotated[Text, BeforeValidator(_id_text), Field(min_length=1, max_length=MAX_ID_CHARS)]
"""A track id: text (an integer is its decimal text)."""
UnixTime = Annotated[float, Field(ge=0.0, le=MAX_UNIX_S)]
"""A Unix time [s] up to :data:`MAX_UNIX_S` (the server's clock decides what is fresh)."""


class OrderIn(BaseModel):
    """An order as the kiosk posts it (``POST /api/orders``)."""

    model_config = _STRICT
    flavors: list[Flavor] = Field(
        min_length=1,
        max_length=MAX_FLAVORS,
        description=f"a list of 1 to {MAX_FLAVORS} flavors of the menu (GET /api/menu), bottom "
        "first; case and spacing are ignored",
    )
    name: Name | None = Field(
        default=None,
        description=f"text of at most {MAX_NAME_CHARS} characters, no control "
        "characters (optional; null: none)",
    )


class PersonIn(BaseModel):
    """One tracked person in a people frame."""

    model_config = _STRICT
    id: TrackId = Field(
        description=f"a string of 1 to {MAX_ID_CHARS} characters (or an "
        "integer), unique in the frame"
    )
    position: list[Coordinate] = Field(
        min_length=3,
        max_length=3,
        description=f"[x, y, z] in the cell's base frame [m], each finite, |x| ≤ {MAX_COORD_M:g}",
    )
    radius: float = Field(
        gt=0.0,
        le=MAX_RADIUS_M,
        description=f"0 < r ≤ {MAX_RADIUS_M:g} m, already inflated by the tracker's uncertainty",
    )
    timestamp: UnixTime = Field(
        description="when the camera saw them (Unix time [s]), within the cell's "
        "ssm.sensor_period_s × ssm.stale_periods of the server's clock"
    )


class PeopleFrameIn(BaseModel):
    """One frame from a vision system (``POST /api/people``): everyone tracked at a moment."""

    model_config = _STRICT
    people: list[PersonIn] = Field(
        max_length=MAX_PEOPLE, description=f"a list of 0 to {MAX_PEOPLE} people"
    )
    timestamp: UnixTime | None = Field(
        default=None,
        description="when the frame was taken (Unix time [s]), within the "
        "staleness of the server's clock (needed when nobody is in it)",
    )


def validated(model: type[M], data: Any, where: str) -> M:
    """``data`` (parsed JSON) as a ``model``, else the :class:`InputError` of its first problem.

    Args:
        model: The request model.
        data: The parsed body.
        where: Where it was posted ("POST /api/orders").

    Raises:
        InputError: Naming the field, the value as posted and what is allowed.

    Example:
        >>> validated(OrderIn, {"flavors": ["vanilla"]}, "POST /api/orders").flavors
        ['vanilla']
    """
    if isinstance(data, model):
        return data
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise input_error(exc.errors(include_url=False), where, model) from None


def input_error(
    errors: Sequence[Mapping[str, Any]],
    where: str,
    body: type[BaseModel] | None = None,
    params: Mapping[str, FieldInfo] | None = None,
) -> InputError:
    """The :class:`InputError` of the first of Pydantic's (or FastAPI's) validation errors.

    Args:
        errors: Each with ``loc``, ``type`` and ``input`` (``ValidationError.errors()``).
        where: Where the value came from ("POST /api/orders").
        body: The body's model: a ``loc`` in it names a field, whose description is what is
            allowed. FastAPI's locations begin with ``body``, ``query``, ``path`` or
            ``header``; plain Pydantic ones with the field.
        params: The query, path and header parameters by name (lower case), for their
            descriptions.
    """
    e: Mapping[str, Any] = errors[0] if errors else {}
    loc = tuple(e.get("loc", ()))
    kind = str(e.get("type", ""))
    source = (
        str(loc[0]) if loc and loc[0] in ("body", "query", "path", "header", "cookie") else "body"
    )
    rest = loc[1:] if loc and loc[0] == source else loc
    if source == "body":
        name, allowed = _body_field(body, rest, kind)
    else:
        name = str(rest[0]) if rest else source
        info = (params or {}).get(name.lower())
        allowed = (info.description if info is not None else None) or "see /openapi.json"
        if info is not None and info.alias:
            name = info.alias
    raw = None if kind == "missing" else e.get("input")
    why = {"missing": "missing", "extra_forbidden": "not a field"}.get(kind, "invalid")
    short = isinstance(raw, str) and len(raw) <= ECHO_CHARS  # its repr is safe text
    err = InputError.invalid(name, raw if short else echo(raw), allowed, where, why=why)
    err.value = echo(raw)
    return err


def _body_field(model: type[BaseModel] | None, loc: tuple[Any, ...], kind: str) -> tuple[str, str]:
    """(the field's name as ``people[0].position[1]``, what it allows) of a body location."""
    name = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in loc).lstrip(".")
    here: Any = model
    info: FieldInfo | None = None
    for p in loc:
        if isinstance(p, int):  # an item: ``here`` already is the items' model, if any
            continue
        fields = here.model_fields if _is_model(here) else {}
        if p not in fields:
            allowed = ", ".join(fields) if fields and kind == "extra_forbidden" else ""
            return name or "body", allowed or "see /openapi.json"
        info = fields[p]
        here = _item_model(info.annotation)
    if not loc or (isinstance(loc[-1], int) and _is_model(here)):  # an object itself
        return name or "body", _shape(here)
    return name, (info.description if info is not None else None) or "see /openapi.json"


def _is_model(t: Any) -> bool:
    return isinstance(t, type) and issubclass(t, BaseModel)


def _item_model(t: Any) -> Any:
    """The model inside an annotation (``list[PersonIn]`` → ``PersonIn``), else ``t``."""
    if get_origin(t) in (list, tuple, Union, types.UnionType):
        for a in get_args(t):
            if _is_model(a):
                return a
    return t


def _shape(model: Any) -> str:
    if not _is_model(model):
        return "see /openapi.json"
    names = ", ".join(f'"{n}"' for n in model.model_fields)
    return f"a JSON object {{{names}}}"


def echo(value: Any) -> Any:
    """A posted value as an error shows it: valid UTF-8 (a lone surrogate as its ``\\ud800``
    text), and at most :data:`ECHO_CHARS` of its JSON text (longer or deeper: the start of
    that text, with ``…``)."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, int):
        return value if value.bit_length() < 600 else f"<an integer of {value.bit_length()} bits>"
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, str):
        s = value.encode("utf-8", "backslashreplace").decode("utf-8")
        return s if len(s) <= ECHO_CHARS else s[:ECHO_CHARS] + "…"
    if isinstance(value, bytes | bytearray):
        return echo(bytes(value[:ECHO_CHARS]).decode("utf-8", "backslashreplace"))
    try:
        text = json.dumps(value, allow_nan=False)
    except (TypeError, ValueError, RecursionError):
        return echo(_safe_repr(value))
    return value if len(text) <= ECHO_CHARS else text[:ECHO_CHARS] + "…"


def _safe_repr(value: Any) -> str:
    try:
        return repr(value)
    except RecursionError:
        return f"<{type(value).__name__} nested too deeply to show>"
