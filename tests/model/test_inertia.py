"""The inertial model: capsule mass properties against MuJoCo's, and every refused value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conebot import ConfigError
from conebot.model.inertia import (
    LinkInertia,
    Motor,
    Payload,
    capsule_link,
    capsule_mass_properties,
)


@pytest.mark.parametrize(("length", "radius"), [(0.3, 0.035), (1.0, 0.06), (0.0, 0.04)])
def test_capsule_mass_properties_equal_mujocos(length: float, radius: float) -> None:
    mujoco = pytest.importorskip("mujoco")
    density = 400.0
    fromto = f"0 0 {-length / 2} 0 0 {length / 2}" if length else None
    shape = f'type="capsule" fromto="{fromto}"' if fromto else 'type="sphere"'
    geom = f'<geom {shape} size="{radius}" density="{density}"/>'
    m = mujoco.MjModel.from_xml_string(
        f"<mujoco><worldbody><body><freejoint/>{geom}</body></worldbody></mujoco>"
    )
    mass, i_axial, i_trans = capsule_mass_properties(length, radius, density)
    assert mass == pytest.approx(m.body_mass[1], rel=1e-12)
    np.testing.assert_allclose(
        sorted(m.body_inertia[1]), sorted([i_trans, i_trans, i_axial]), rtol=1e-10
    )


def test_capsule_link_runs_along_the_link_in_its_frame() -> None:
    l1 = capsule_link(0, 0.25, 0.0, 0.05, 400.0, mass=1.0)
    assert l1.mass == 1.0 and l1.com == (0.0, -0.125, 0.0)
    assert l1.inertia[1] < l1.inertia[0] == l1.inertia[2]  # axial moment about y1 smallest
    l2 = capsule_link(1, 0.25, 0.3, 0.035, 400.0)
    assert l2.com == (-0.15, 0.0, 0.0) and l2.inertia[0] < l2.inertia[1]
    # mass from density × volume: a cylinder of 0.3 m and a sphere of 0.035 m
    assert l2.mass == pytest.approx(400 * math.pi * 0.035**2 * (0.3 + 4 / 3 * 0.035), rel=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mass": 0.0}, r"mass = 0\.0 is invalid; allowed: finite and > 0"),
        ({"mass": -1.0}, r"mass = -1\.0 is invalid"),
        ({"mass": math.nan}, r"mass = nan is invalid"),
        ({"inertia": (1.0, 1.0, -1.0, 0.0, 0.0, 0.0)}, r"not positive definite"),
        ({"inertia": (1.0, 1.0, 1.0, 2.0, 0.0, 0.0)}, r"not positive definite"),
        ({"inertia": (1.0, 1.0, 3.0, 0.0, 0.0, 0.0)}, r"not physically realisable"),
        ({"com": (0.0, math.inf, 0.0)}, r"com = \(0\.0, inf, 0\.0\) is invalid"),
    ],
)
def test_link_inertia_refuses(kwargs: dict[str, object], match: str) -> None:
    base: dict[str, object] = {
        "mass": 1.0,
        "com": (0.0, 0.0, 0.0),
        "inertia": (1.0, 1.0, 1.0, 0.0, 0.0, 0.0),
        "source": "t: link 1",
    }
    with pytest.raises(ConfigError, match=r"^t: link 1\.\w+ = .*" + match.split(" = ")[-1]):
        LinkInertia(**{**base, **kwargs})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"torque_max": 0.0}, "torque_max"),
        ({"torque_max": -2.0}, "torque_max"),
        ({"torque_max": math.nan}, "torque_max"),
        ({"gear_ratio": 0.0}, "gear_ratio"),
        ({"rotor_inertia": -1e-6}, "rotor_inertia"),
        ({"viscous": -0.1}, "viscous"),
        ({"coulomb": math.inf}, "coulomb"),
    ],
)
def test_motor_refuses(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ConfigError, match=rf"m: joint 2\.{field} = .* is invalid"):
        Motor(**{"torque_max": 1.0, **kwargs, "source": "m: joint 2"})  # type: ignore[arg-type]


def test_motor_armature_is_the_reflected_rotor_inertia() -> None:
    assert Motor(5.0, gear_ratio=100.0, rotor_inertia=3e-5).armature == pytest.approx(0.3)


def test_payload_grows_with_the_order() -> None:
    p = Payload(0.02, 0.085, (("mango", 0.1),))
    assert p.full(()) == 0.02
    assert p.full(("vanilla", "mango")) == pytest.approx(0.02 + 0.085 + 0.1)
    for bad in (
        {"cone_mass": -0.1},
        {"portion_mass": math.nan},
        {"radius": 0.0},
        {"portions": (("mango", -1.0),)},
    ):
        with pytest.raises(ConfigError, match="is invalid"):
            Payload(**bad)  # type: ignore[arg-type]
