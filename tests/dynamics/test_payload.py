"""The cone's payload over a plan's timeline (conebot.dynamics.payload), on a timeline written
out here: zero until the cone dwell, each portion growing linearly over its dispensing dwell,
the full cone until the hand-over ends; a station without a dwell changes it as the arm
leaves. On a real plan: the full mass is the order's and the schedule never decreases
before the hand-over."""

from __future__ import annotations

import types

import numpy as np
import pytest

from conebot.config import load_cell
from conebot.dynamics.payload import payload_pieces, payload_schedule
from conebot.model.inertia import Payload
from conebot.planning import plan_order

PAYLOAD = Payload(cone_mass=0.02, portion_mass=0.06, portions=(("mango", 0.09),))


def _timeline(*segs: tuple[str, str, str, float]) -> types.SimpleNamespace:
    """(kind, origin, target, duration) back to back from t = 0."""
    out, t = [], 0.0
    for kind, origin, target, dur in segs:
        out.append(
            types.SimpleNamespace(
                kind=kind, origin=origin, target=target, start_s=t, duration_s=dur, move=None
            )
        )
        t += dur
    return types.SimpleNamespace(segments=out, cycle_time_s=t)


CYCLE = _timeline(
    ("move", "home", "cone", 1.0),
    ("dwell", "cone", "cone", 0.5),
    ("move", "cone", "vanilla", 1.0),
    ("dwell", "vanilla", "vanilla", 2.0),
    ("move", "vanilla", "mango", 1.0),
    ("dwell", "mango", "mango", 1.0),
    ("move", "mango", "customer", 1.0),
    ("dwell", "customer", "customer", 1.5),
    ("move", "customer", "home", 1.0),
)


def test_the_payload_follows_the_timeline() -> None:
    t = np.array([0.5, 1.0, 1.2, 2.0, 3.5, 4.5, 5.5, 6.0, 7.0, 8.0, 9.0, 9.5, 10.0])
    full = 0.02 + 0.06 + 0.09
    expected = [
        0.0,
        0.02,
        0.02,
        0.02,
        0.02 + 0.03,
        0.08,
        0.08,
        0.08 + 0.045,
        full,
        full,
        full,
        0.0,
        0.0,
    ]
    # at the hand-over's end (9.0) the larger: still carried; then nothing on the way home
    np.testing.assert_allclose(payload_schedule(CYCLE, PAYLOAD, t), expected, atol=1e-15)


def test_a_station_without_a_dwell_changes_the_payload_as_the_arm_leaves() -> None:
    plan = _timeline(
        ("move", "home", "cone", 1.0),
        ("move", "cone", "mango", 1.0),
        ("move", "mango", "customer", 1.0),
        ("move", "customer", "home", 1.0),
    )
    pieces = payload_pieces(plan, PAYLOAD)
    assert [(m0, m1) for _, _, m0, m1 in pieces] == [
        (0.0, 0.0),
        (0.02, 0.02),
        (0.11, 0.11),
        (0.0, 0.0),
    ]


def test_via_moves_carry_the_payload_unchanged() -> None:
    plan = _timeline(
        ("move", "home", "cone", 1.0),
        ("dwell", "cone", "cone", 0.5),
        ("move", "cone", "via", 1.0),
        ("move", "via", "vanilla", 1.0),
    )
    assert [p[2] for p in payload_pieces(plan, PAYLOAD)] == [0.0, 0.02, 0.02, 0.02]


def test_the_schedule_broadcasts_over_any_shape() -> None:
    t = np.linspace(0.0, CYCLE.cycle_time_s, 24).reshape(2, 3, 4)
    out = payload_schedule(CYCLE, PAYLOAD, t)
    assert out.shape == (2, 3, 4)
    np.testing.assert_array_equal(out.ravel(), payload_schedule(CYCLE, PAYLOAD, t.ravel()))
    assert payload_schedule(CYCLE, PAYLOAD, 9.0).shape == ()


@pytest.mark.parametrize("order", [("vanilla",), ("chocolate", "mango", "vanilla")])
def test_on_a_real_plan_the_cone_fills_up_to_the_order_s_mass(order: tuple[str, ...]) -> None:
    cell = load_cell("compact")
    plan = plan_order(list(order), cell)
    t = np.linspace(0.0, plan.cycle_time_s, 4001)
    m = payload_schedule(plan, PAYLOAD, t)
    handed = max(
        s.start_s + s.duration_s
        for s in plan.segments
        if s.kind == "dwell" and s.target == "customer"
    )
    before = t < handed
    assert np.all(np.diff(m[before]) >= -1e-15)  # it only fills before the hand-over
    assert m[before].max() == pytest.approx(PAYLOAD.full(order), abs=1e-15)
    assert m[0] == 0.0 and m[-1] == 0.0
