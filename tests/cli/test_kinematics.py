"""conebot fk, jacobian, singularity, symbolic: values and JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.helpers import run


def test_fk_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "fk", "0", "0", "0", "0", "--json")
    assert code == 0
    data = json.loads(out)
    assert data["T"][0][3] == pytest.approx(math.sqrt(2))
    assert data["T"][2][3] == pytest.approx(2 - math.sqrt(2))
    assert len(data["frames"]) == 5 and data["frames"][1] == [0, 0, 1]


def test_fk_degrees_and_negative_numbers(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "fk", "-90", "0", "0", "45", "--deg", "--json")
    assert code == 0
    T = json.loads(out)["T"]
    assert T[1][3] == pytest.approx(-(math.sqrt(0.5) + 1))  # level link 4, facing −y


def test_jacobian_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "jacobian", "0.1", "0.2", "0.3", "0.4", "--json")
    data = json.loads(out)
    assert code == 0 and data["rank"] == 4
    assert len(data["J"]) == 6 and len(data["J"][0]) == 4 and len(data["singular_values"]) == 4


def test_singularity_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "singularity", "0", "0", "135", "0", "--deg", "--json")
    data = json.loads(out)
    assert code == 0
    assert data["class"] == "elbow-stretched" and data["rank"] == 3
    assert data["margin"] == pytest.approx(0, abs=1e-12)
    assert set(data) >= {"rank", "singular_values", "task_det", "class", "margin"}


def test_paper_table(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys, "singularity", "45", "45", "32", "81", "--deg", "--paper-table", "--json"
    )
    data = json.loads(out)
    assert code == 0 and data["rank"] == 3
    assert [round(s, 4) for s in data["singular_values"]] == [3.3671, 0.8373, 0.2658, 0.0]


def test_symbolic_cli(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "symbolic", "--jacobian", "--latex")
    assert code == 0 and "\\sin" in out and "a_{4}" in out
    code, out, _ = run(capsys, "symbolic")
    assert code == 0 and out.startswith("T04[1,1] = cos(q1)*cos(-gamma + q2 + q3 + q4)")


@pytest.mark.parametrize("command", ["fk", "jacobian", "singularity"])
def test_cell_gives_the_cells_arm(capsys: pytest.CaptureFixture[str], command: str) -> None:
    from conebot import fk, jacobian, load_cell

    arm = load_cell("compact").arm
    q = [0.1, 0.2, 0.3, 0.4]
    code, out, _ = run(capsys, command, *map(str, q), "--cell", "compact", "--json")
    assert code == 0
    d = json.loads(out)
    if command == "fk":
        np.testing.assert_allclose(d["T"], fk(arm, q), atol=1e-12)
    elif command == "jacobian":
        np.testing.assert_allclose(d["J"], jacobian(arm, q), atol=1e-12)
    else:
        from conebot import singularity_report

        assert d["margin"] == pytest.approx(singularity_report(arm, q).margin_m, abs=1e-12)


def test_arm_and_cell_are_exclusive(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "fk", "0", "0", "0", "0", "--cell", "compact", "--arm", "x.toml")
    assert code == 2 and "not allowed with argument" in err


def test_negative_exponents_are_numbers_not_flags(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "fk", "-1e-3", "-.5", "0", "0", "--json")
    assert code == 0
    from conebot import fk, seed_arm

    np.testing.assert_allclose(json.loads(out)["T"], fk(seed_arm(), [-1e-3, -0.5, 0, 0]))


def test_paper_table_refuses_an_arm_it_would_ignore(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(
        capsys, "singularity", "45", "45", "32", "81", "--deg", "--paper-table", "--cell", "compact"
    )
    assert code == 2 and "--arm and --cell do not apply" in err
