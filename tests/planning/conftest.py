"""Shared cells for the planning tests."""

from __future__ import annotations

import pytest

from conebot.config import default_cell, load_cell
from conebot.model.cell import Cell


@pytest.fixture(scope="module")
def cell() -> Cell:
    return default_cell()


@pytest.fixture(scope="module")
def compact() -> Cell:
    return load_cell("compact")
