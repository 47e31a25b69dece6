"""Shared, computed once: the compact cell, its plans, a serial safety sweep and a serial
layout search (the references every executor must reproduce bit for bit)."""

from __future__ import annotations

import pytest

from conebot import load_cell, plan_order
from conebot.planning import Cell, Plan
from conebot.sweep import SafetySweep, safety_sweep
from conebot.sweep.layout import LayoutResult, cell_document
from conebot.sweep.layout import search_layout as _search
from conebot.sweep.layout_space import LayoutSpace, layout_space

SMALL_N, SMALL_K, SMALL_SEED = 4, 2, 11
LAYOUT_BUDGET, LAYOUT_SEED = 5, 3
LAYOUT_ORDERS = [("mango",)]


@pytest.fixture(scope="session")
def compact() -> Cell:
    return load_cell("compact")


@pytest.fixture(scope="session")
def plans(compact: Cell) -> list[Plan]:
    return [plan_order(("mango",), compact), plan_order(("vanilla", "chocolate"), compact)]


@pytest.fixture(scope="session")
def serial_safety(compact: Cell, plans: list[Plan]) -> SafetySweep:
    return safety_sweep(compact, plans, SMALL_N, SMALL_K, SMALL_SEED, chunk=1)


@pytest.fixture(scope="session")
def space(compact: Cell) -> LayoutSpace:
    return layout_space(compact, cell_document("compact"), orders=LAYOUT_ORDERS)


@pytest.fixture(scope="session")
def serial_layout(space: LayoutSpace) -> LayoutResult:
    return _search(space, LAYOUT_BUDGET, LAYOUT_SEED)
