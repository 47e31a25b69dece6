"""[arm.dynamics] and [arm.payload]: shipped values, defaults, and errors naming file and field."""

from __future__ import annotations

from pathlib import Path

import pytest

from conebot import ConfigError, load_arm
from conebot.config import load_cell
from conebot.model.inertia import capsule_link

BASE = """[arm]
d1_m = 0.25
a2_m = 0.30
a3_m = 0.28
a4_m = 0.10
gamma_deg = 20.0
acceleration_max_deg_s2 = 720.0
"""


def write(tmp_path: Path, body: str) -> Path:
    p = tmp_path / "arm.toml"
    p.write_text(BASE + body)
    return p


def test_shipped_cells_carry_an_inertial_model() -> None:
    for name in ("default", "compact"):
        dyn = load_cell(name).arm.dynamics
        assert dyn is not None
        if name == "compact":
            assert dyn.torque_max.tolist() == [12.0, 12.0, 6.0, 2.0]
        assert all(link.mass > 0 for link in dyn.links)
        assert all(m.torque_max > 0 for m in dyn.motors)
        assert dyn.payload.full(("vanilla",) * 3) == pytest.approx(0.02 + 3 * 0.085)


def test_defaults_come_from_the_capsules(tmp_path: Path) -> None:
    arm = load_arm(write(tmp_path, "[arm.dynamics]\ntorque_max_nm = 5\n"))
    assert arm.dynamics is not None
    # no cell: the default link radius 0.05 m and the default density
    assert arm.dynamics.links[1] == capsule_link(1, 0.25, 0.30, 0.05, 400.0)
    assert arm.dynamics.payload.full(("x",)) == 0.0
    assert arm.dynamics.motors[3].gear_ratio == 1.0 and arm.dynamics.motors[3].coulomb == 0.0


def test_explicit_values_are_used(tmp_path: Path) -> None:
    arm = load_arm(
        write(
            tmp_path,
            """[arm.dynamics]
link_mass_kg = [1, 2, 3, 4]
link_com_m = [[0, -0.1, 0], [-0.1, 0, 0], [-0.1, 0, 0.01], [-0.05, 0, 0]]
link_inertia_kgm2 = [[1e-3, 1e-3, 1e-3, 0, 0, 0], [1e-3, 2e-3, 2e-3, 1e-4, 0, 0],
                     [1e-3, 1e-3, 1e-3, 0, 0, 0], [1e-3, 1e-3, 1e-3, 0, 0, 1e-4]]
torque_max_nm = [10, 20, 30, 40]
gear_ratio = 50
rotor_inertia_kgm2 = 1e-5
viscous_nm_s_rad = [0.1, 0.2, 0.3, 0.4]
coulomb_nm = 0.2
[arm.payload]
cone_mass_kg = 0.03
portion_mass_kg = 0.1
com_m = [0, 0.04, 0]
radius_m = 0.02
""",
        )
    )
    dyn = arm.dynamics
    assert dyn is not None
    assert [link.mass for link in dyn.links] == [1, 2, 3, 4]
    assert dyn.links[2].com == (-0.1, 0.0, 0.01)
    assert dyn.links[1].inertia == (1e-3, 2e-3, 2e-3, 1e-4, 0.0, 0.0)
    assert dyn.motors[2].viscous == 0.3 and dyn.motors[0].armature == pytest.approx(50**2 * 1e-5)
    assert dyn.payload.com == (0.0, 0.04, 0.0) and dyn.payload.radius == 0.02


@pytest.mark.parametrize(
    ("body", "match"),
    [
        (
            "[arm.dynamics]\nlink_mass_kg = 1\n",
            r"arm\.toml: arm\.dynamics: missing required "
            r"field torque_max_nm",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 0\n",
            r"arm\.toml: arm\.dynamics\.torque_max_nm = 0 is "
            r"invalid for joint 1 \(0\); allowed: one number or 4, \(0, 1e5\]",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = [1, 1, -2, 1]\n",
            r"torque_max_nm = \[1, 1, -2, 1\] "
            r"is invalid for joint 3",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = nan\n",
            r"arm\.dynamics\.torque_max_nm = nan is not a "
            r"number \(NaN\)",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\nlink_mass_kg = [1, 0, 1, 1]\n",
            r"arm\.dynamics\.link_mass_kg = \[1, 0, 1, 1\] is invalid for joint 2",
        ),
        ("[arm.dynamics]\ntorque_max_nm = 1\nlink_mass_kg = -1\n", r"link_mass_kg = -1 is invalid"),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\nlink_inertia_kgm2 = [[1, 1, 1, 0, 0, 0], "
            "[1, 1, 1, 0, 0, 0], [1, 1, -1, 0, 0, 0], [1, 1, 1, 0, 0, 0]]\n",
            r"arm\.toml: arm\.dynamics\.link_inertia_kgm2\[2\] = \[1, 1, -1, 0, 0, 0\] is not "
            r"positive definite",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\nlink_inertia_kgm2 = [[1, 1, 1, 0, 0, 0], "
            "[1, 1, 1, 0, 0, 0], [1, 1, 3, 0, 0, 0], [1, 1, 1, 0, 0, 0]]\n",
            r"link_inertia_kgm2\[2\] = \[1, 1, 3, 0, 0, 0\] is not physically realisable",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\nlink_inertia_kgm2 = [[1, 1, 1]]\n",
            r"arm\.dynamics\.link_inertia_kgm2 = \[\[1, 1, 1\]\] is invalid; allowed: 4 lists",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\nlink_com_m = [[0, 0, nan], [0, 0, 0], [0, 0, 0], "
            "[0, 0, 0]]\n",
            r"arm\.dynamics\.link_com_m = .* is not finite",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\nfriction = 2\n",
            r"arm\.dynamics: unknown field\(s\) "
            r"friction; allowed: link_mass_kg",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\n[arm.payload]\ncone_mass_kg = nan\n",
            r"arm\.toml: arm\.payload\.cone_mass_kg = nan is not a number \(NaN\)",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\n[arm.payload]\nportion_mass_kg = -0.1\n",
            r"arm\.payload\.portion_mass_kg = -0\.1 is invalid; allowed: 0\.\.100 \[kg\]",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\n[arm.payload]\nportions_kg = { mango = -1 }\n",
            r"arm\.payload\.portions_kg\.mango = -1 is invalid",
        ),
        (
            "[arm.dynamics]\ntorque_max_nm = 1\n[arm.payload]\nradius_m = 0\n",
            r"arm\.payload\.radius_m = 0 is invalid",
        ),
        (
            "[arm.payload]\ncone_mass_kg = 0.1\n",
            r"arm\.toml: arm\.payload needs an "
            r"\[arm\.dynamics\] table",
        ),
        ("dynamics = 3\n", r"arm\.toml: arm\.dynamics must be a table"),
    ],
)
def test_bad_fields_name_file_field_and_value(tmp_path: Path, body: str, match: str) -> None:
    # a plain key of [arm] goes before the sub-tables, a sub-table after
    p = tmp_path / "arm.toml"
    p.write_text(BASE + body)
    with pytest.raises(ConfigError, match=match):
        load_arm(p)


def test_portions_must_name_menu_flavors(tmp_path: Path) -> None:
    from importlib import resources

    text = resources.files("conebot.data").joinpath("compact.toml").read_text("utf-8")
    text = text.replace("radius_m = 0.03\n", "radius_m = 0.03\nportions_kg = { pistachio = 0.1 }\n")
    p = tmp_path / "cell.toml"
    p.write_text(text)
    with pytest.raises(
        ConfigError,
        match=r"portions_kg names 'pistachio', which is not on the "
        r"menu; menu: vanilla, chocolate, mango",
    ):
        load_cell(p)
