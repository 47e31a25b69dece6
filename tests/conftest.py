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
