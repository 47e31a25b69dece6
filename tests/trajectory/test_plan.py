"""The plan type: sampling."""

from __future__ import annotations

import numpy as np
import pytest

from conebot import InputError
from conebot.config import default_cell
from conebot.planning import plan_order


def test_sample_ends_at_the_cycle_end_and_matches_evaluate() -> None:
    plan = plan_order(["mango"], default_cell())
    t, q, _, _ = plan.sample(0.07)
    assert t[0] == 0 and t[-1] == plan.cycle_time_s and np.all(np.diff(t) > 0)
    q2 = plan.evaluate(t)[0]
    np.testing.assert_array_equal(q, q2)
    with pytest.raises(InputError, match="dt must be finite"):
        plan.sample(0.0)
