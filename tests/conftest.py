from __future__ import annotations

import numpy as np
import pytest

from conebot import Arm, seed_arm


@pytest.fixture
def arm() -> Arm:
    return seed_arm()


@pytest.fixture
def odd_arm() -> Arm:
    """Unequal links and γ ≠ π/4: catches formulas that only hold for the seed values."""
    return Arm(d1=0.4, a2=0.7, a3=0.45, a4=0.2, gamma=0.3, name="odd")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261212)


def hand_over_station(cell, station: str):  # type: ignore[no-untyped-def]
    """A hand (8 cm sphere) that comes in 0.25 m above a station at t = 1 s, stays until 6 s
    and leaves by 7 s: the 'person in the path' scenario of the SSM tests."""
    from conebot.obstacles import MovingSphere

    pos = cell.station(station).position
    assert pos is not None
    hand = pos + np.array([0.0, 0.0, 0.25])
    away = hand + np.array([0.0, -2.0, 0.0])
    return MovingSphere(
        "hand", 0.08, np.array([0.0, 1.0, 6.0, 7.0]), np.array([away, hand, hand, away])
    )
