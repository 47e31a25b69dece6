"""The paper's trajectory planning: the typo (error 4) and unsynchronized joints (error 3)."""

from __future__ import annotations

import math

import pytest

from conebot.paper import (
    paper_deceleration_listing,
    paper_deceleration_text,
    paper_joint4_peak_accel,
    paper_move,
)


def test_paper_deceleration_typo() -> None:
    alpha, ts = math.radians(20), 2.1213203435596424
    # the listing's law is continuous with the acceleration phase at t_s and ends at π/2
    assert paper_deceleration_listing(ts, alpha, ts) == pytest.approx(0.5 * alpha * ts**2)
    assert paper_deceleration_listing(2 * ts, alpha, ts) == pytest.approx(math.pi / 2)
    # the text's "2αt_s t²" is not
    assert abs(paper_deceleration_text(2 * ts, alpha, ts) - math.pi / 2) > 1.0


def test_paper_unsynchronized_planning_breaks_joint_4() -> None:
    alpha = math.radians(10)
    cone, mango = [math.pi / 2, 0.2, 0.2], [0.8, 0.8, 0.8]
    # each joint on its own law: q4 = const − q2 − q3 accelerates at 2α
    assert paper_joint4_peak_accel(cone, mango, alpha) == pytest.approx(2 * alpha)
    # and the stacked samples are all shown on joint 3's time axis
    t, traj = paper_move([0, 0, 0], cone, alpha, 20)
    assert traj[0, -1] == pytest.approx(math.pi / 2)  # q1 arrives...
    assert t[-1] == pytest.approx(2 * math.sqrt(0.2 / alpha))  # ...at q3's end time
    assert t[-1] < 2 * math.sqrt((math.pi / 2) / alpha) / 2  # less than half what q1 needs
