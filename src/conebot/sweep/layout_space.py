"""The layout search's space: which stations (and links) vary, within which bounds, and a
point of it as a cell document.

A decision vector holds three TCP coordinates per searched station (home stays where it is),
then, with ``vary`` ``"links"`` or ``"both"``, the lengths a2, a3, a4. :func:`layout_space`
builds the bounds about the shipped cell (each station's box must hold a position the arm
reaches with the cone level); :func:`candidate_document` turns a vector back into the cell's
TOML document, the file a candidate is loaded from (:mod:`conebot.sweep.layout` searches it).
"""

from __future__ import annotations

import copy
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from conebot._validate import FloatArray
from conebot.errors import InputError
from conebot.ik.closed_form import workspace_excess
from conebot.model.cell import Cell

Vary = Literal["stations", "links", "both"]
VARY: tuple[Vary, ...] = ("stations", "links", "both")
DEFAULT_SPAN_M = (0.10, 0.10, 0.05)
"""Half-widths (x, y, z) of each station's box about its shipped position [m]."""
DEFAULT_LINK_FRACTION = 0.2
"""Links a2, a3, a4 vary within ±20 % of the shipped arm."""
DEFAULT_NOZZLE_SPACING_M = 0.12
"""Smallest distance between two flavor stations (nozzles) [m]."""
LINKS = ("a2_m", "a3_m", "a4_m")


@dataclass(frozen=True, slots=True)
class LayoutSpace:
    """What the search may change, within which bounds.

    Attributes:
        document: The cell's TOML document (parsed) that candidates are made from.
        stations: Names of the stations searched, in vector order (3 coordinates each).
        lower: Lower bounds of the decision vector (D,) [m].
        upper: Upper bounds (D,) [m].
        start: The shipped cell's vector (D,) [m].
        links: Whether a2, a3, a4 follow the station coordinates in the vector.
        nozzle_spacing_m: Smallest distance between flavor stations [m].
        orders: The orders whose worst cycle time is minimised.
    """

    document: Mapping[str, Any]
    stations: tuple[str, ...]
    lower: FloatArray
    upper: FloatArray
    start: FloatArray
    links: bool
    nozzle_spacing_m: float
    orders: tuple[tuple[str, ...], ...]
    menu: tuple[str, ...] = field(default=())


def layout_space(
    cell: Cell,
    document: Mapping[str, Any],
    vary: Vary = "stations",
    span_m: Sequence[float] = DEFAULT_SPAN_M,
    link_fraction: float = DEFAULT_LINK_FRACTION,
    nozzle_spacing_m: float = DEFAULT_NOZZLE_SPACING_M,
    orders: Sequence[tuple[str, ...]] | None = None,
    boxes: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
) -> LayoutSpace:
    """The search space for a cell (``document`` is the TOML it was loaded from).

    Args:
        cell: The loaded cell.
        document: Its parsed TOML.
        vary: ``"stations"``, ``"links"`` or ``"both"``.
        span_m: Half-widths of each station's box [m] (x, y, z), each ≥ 0.
        link_fraction: Relative range of a2, a3, a4, in [0, 0.9].
        nozzle_spacing_m: Smallest distance between flavor stations [m].
        orders: Orders to minimise the worst cycle of (default: all of the menu).
        boxes: Explicit (lower, upper) corners per station name, replacing the span there.

    Raises:
        InputError: A bad ``vary``, span or fraction, or a station whose box holds no position
            the arm can reach with the cone level.
    """
    if vary not in VARY:
        raise InputError.invalid("vary", vary, ", ".join(VARY))
    span = np.asarray(span_m, dtype=float)
    if span.shape != (3,) or not np.all(np.isfinite(span) & (span >= 0)):
        raise InputError.invalid("span_m", list(span_m), "3 finite half-widths ≥ 0 [m]")
    if not (0.0 <= link_fraction <= 0.9):
        raise InputError.invalid("link_fraction", link_fraction, "0..0.9")
    searched = vary in ("stations", "both")
    names = tuple(n for n in cell.stations if n != "home") if searched else ()
    lo, hi, x0 = [], [], []
    for n in names:
        p = cell.station_tcp(n)
        a, b = (
            (np.asarray(boxes[n][0], float), np.asarray(boxes[n][1], float))
            if boxes and n in boxes
            else (p - span, p + span)
        )
        _check_box(cell, n, a, b)
        lo += a.tolist()
        hi += b.tolist()
        x0 += np.clip(p, a, b).tolist()
    links = vary in ("links", "both")
    if links:
        for v in (cell.arm.a2, cell.arm.a3, cell.arm.a4):
            lo.append(v * (1 - link_fraction))
            hi.append(v * (1 + link_fraction))
            x0.append(v)
    if not lo or np.all(np.array(hi) - np.array(lo) <= 0):
        raise InputError("layout search: nothing to vary (every range is empty)")
    from conebot.planning.planner import all_orders

    use = tuple(tuple(o) for o in orders) if orders else tuple(all_orders(cell))
    return LayoutSpace(
        document,
        names,
        np.array(lo),
        np.array(hi),
        np.array(x0),
        links,
        float(nozzle_spacing_m),
        use,
        cell.menu,
    )


def _check_box(cell: Cell, name: str, lo: FloatArray, hi: FloatArray) -> None:
    """A station's box must be well formed and hold a position the arm reaches level."""
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo) & (lo <= hi)):
        raise InputError.invalid(
            f"bounds of station {name!r}",
            [lo.tolist(), hi.tolist()],
            "lower ≤ upper corners, 3 finite numbers each [m]",
        )
    g = np.linspace(0, 1, 5)
    pts = lo + (hi - lo) * np.array(list(itertools.product(g, g, g)))
    if np.all(workspace_excess(cell.arm, pts) > 0):
        box = ", ".join(f"{c} ∈ [{a:.3f}, {b:.3f}]" for c, a, b in zip("xyz", lo, hi, strict=True))
        raise InputError(
            f"bounds of station {name!r} ({box} m) hold no position the arm "
            f"'{cell.arm.name}' can reach with the cone level; allowed: a box "
            "that meets its workspace"
        )


def candidate_document(
    space: LayoutSpace, x: FloatArray, name: str | None = None
) -> dict[str, Any]:
    """The TOML document of the candidate ``x`` (stations as ``position_m``)."""
    doc = copy.deepcopy(dict(space.document))
    st = doc["stations"]
    keys = {" ".join(k.split()).lower(): k for k in st}
    for i, n in enumerate(space.stations):
        t = {k: v for k, v in st[keys[n]].items() if k not in ("q_deg", "q_rad", "branch")}
        t["position_m"] = [float(v) for v in x[3 * i : 3 * i + 3]]
        st[keys[n]] = t
    if space.links:
        arm = dict(doc["arm"])
        for k, v in zip(LINKS, x[3 * len(space.stations) :], strict=True):
            arm[k] = float(v)
        doc["arm"] = arm
    cell = dict(doc.get("cell", {}))
    cell["name"] = name or f"{cell.get('name', 'cell')}-layout"
    doc["cell"] = cell
    return doc
