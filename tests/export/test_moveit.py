"""conebot export moveit: the package's files read back with what is installable without ROS
(catkin_pkg for package.xml, PyYAML against the keys the ROS docs name, the URDF and SRDF as
the robot description tests check them, Python's compiler for the launch file), and the
command line's folder rules."""

from __future__ import annotations

import ast
import functools
import json
import re
import tomllib
from pathlib import Path
from typing import Any

import pytest

from conebot import InputError
from conebot.config import load_cell
from conebot.export.frames import JOINT_NAMES
from conebot.export.moveit import (
    EXEC_DEPENDS,
    moveit_files,
    package_name,
    write_moveit_package,
)
from conebot.export.srdf import srdf
from conebot.export.urdf import cell_urdf
from tests.helpers import run

CELLS = ("compact", "counter", "default")
DATA = Path(__file__).resolve().parents[2] / "src" / "conebot" / "data"


@functools.cache
def files(name: str) -> dict[str, str]:
    return moveit_files(load_cell(name))


def _yaml(name: str, path: str) -> Any:
    yaml = pytest.importorskip("yaml")
    return yaml.safe_load(files(name)[path])


@pytest.mark.parametrize("name", CELLS)
def test_package_xml_is_a_valid_format_3_ament_package(name: str) -> None:
    catkin_pkg = pytest.importorskip("catkin_pkg.package")
    pkg = catkin_pkg.parse_package_string(files(name)["package.xml"])
    pkg.validate()  # raises on any error of REP 149
    assert pkg.package_format == 3 and pkg.name == f"conebot_{name}_moveit_config"
    assert pkg.get_build_type() == "ament_cmake"
    assert [d.name for d in pkg.buildtool_depends] == ["ament_cmake"]
    assert sorted(d.name for d in pkg.exec_depends) == sorted(EXEC_DEPENDS)
    assert {
        "moveit_ros_move_group",
        "joint_trajectory_controller",
        "controller_manager",
        "moveit_configs_utils",
        "hardware_interface",
    } <= set(EXEC_DEPENDS)
    assert pkg.maintainers[0].email == "user@example.com"
    cmake = files(name)["CMakeLists.txt"]
    assert f"project({pkg.name})" in cmake and "find_package(ament_cmake REQUIRED)" in cmake
    assert "install(DIRECTORY config launch DESTINATION share/${PROJECT_NAME})" in cmake


@pytest.mark.parametrize("name", CELLS)
def test_the_controllers_the_limits_and_the_solver_have_the_keys_ros_names(name: str) -> None:
    c = load_cell(name)
    ros2 = _yaml(name, "config/ros2_controllers.yaml")
    cm = ros2["controller_manager"]["ros__parameters"]
    assert cm["update_rate"] == round(c.driver.rate_hz) and isinstance(cm["update_rate"], int)
    assert cm["joint_trajectory_controller"]["type"] == (
        "joint_trajectory_controller/JointTrajectoryController"
    )
    assert cm["joint_state_broadcaster"]["type"] == (
        "joint_state_broadcaster/JointStateBroadcaster"
    )
    jtc = ros2["joint_trajectory_controller"]["ros__parameters"]
    assert jtc["joints"] == list(JOINT_NAMES)
    assert jtc["command_interfaces"] == ["position"]
    assert jtc["state_interfaces"] == ["position", "velocity"]
    for j, joint in enumerate(JOINT_NAMES):
        assert jtc["constraints"][joint] == {
            "trajectory": c.driver.tracking_tolerance[j],
            "goal": c.driver.station_tolerance,
        }
    moveit = _yaml(name, "config/moveit_controllers.yaml")
    assert moveit["moveit_controller_manager"] == (
        "moveit_simple_controller_manager/MoveItSimpleControllerManager"
    )
    simple = moveit["moveit_simple_controller_manager"]
    assert simple["controller_names"] == ["joint_trajectory_controller"]
    assert simple["joint_trajectory_controller"] == {
        "type": "FollowJointTrajectory",
        "action_ns": "follow_joint_trajectory",
        "default": True,
        "joints": list(JOINT_NAMES),
    }
    kin = _yaml(name, "config/kinematics.yaml")
    assert kin["arm"]["kinematics_solver"] == "kdl_kinematics_plugin/KDLKinematicsPlugin"
    assert kin["arm"]["kinematics_solver_timeout"] > 0
    limits = _yaml(name, "config/joint_limits.yaml")
    assert list(limits["joint_limits"]) == list(JOINT_NAMES)


# What moveit_configs_utils.launches.generate_demo_launch (Humble and later) includes from
# the package's own launch/ folder: it fails on a missing one (warehouse_db only with db:=true;
# static_virtual_joint_tfs only if present, and the SRDF has no virtual joint).
DEMO_INCLUDES = ("rsp", "move_group", "moveit_rviz", "warehouse_db", "spawn_controllers")


@pytest.mark.parametrize("name", CELLS)
def test_every_launch_file_the_demo_includes_is_there_and_loads_the_package_files(
    name: str,
) -> None:
    f = files(name)
    launches = sorted(p for p in f if p.startswith("launch/"))
    assert launches == sorted(f"launch/{n}.launch.py" for n in ("demo", *DEMO_INCLUDES))
    for path in launches:
        launch = f[path]
        tree = ast.parse(launch)
        compile(tree, path, "exec")
        assert any(
            isinstance(n, ast.FunctionDef) and n.name == "generate_launch_description"
            for n in tree.body
        )
        kind = path.removeprefix("launch/").removesuffix(".launch.py")
        assert f"import generate_{kind}_launch\n" in launch
        assert f"return generate_{kind}_launch(moveit_config)" in launch
        named = re.findall(r'file_path="([^"]+)"', launch)
        assert len(named) == 5 and set(named) <= set(f)
        assert f'package_name="{package_name(load_cell(name))}"' in launch
        assert launch.replace(kind, "demo") == f["launch/demo.launch.py"]  # one configuration
    # read by moveit_configs_utils at this default path whenever its Pilz pipeline is loaded
    pilz = _yaml(name, "config/pilz_cartesian_limits.yaml")["cartesian_limits"]
    assert set(pilz) == {"max_trans_vel", "max_trans_acc", "max_trans_dec", "max_rot_vel"}
    acc = (
        tomllib.loads((DATA / f"{name}.toml").read_text("utf-8"))
        .get("cell", {})
        .get("cone_accel_max_mps2")
    )
    if acc is not None:
        assert (pilz["max_trans_acc"], pilz["max_trans_dec"]) == (acc, -acc)
    assert pilz["max_trans_vel"] > 0 and pilz["max_trans_acc"] > 0 > pilz["max_trans_dec"]
    assert f[f"config/{name}.urdf"] == cell_urdf(load_cell(name))
    assert f[f"config/{name}.srdf"] == srdf(load_cell(name))


def test_write_refuses_a_full_folder_unless_forced_and_bad_names(tmp_path: Path) -> None:
    c = load_cell("compact")
    target = tmp_path / "pkg"
    written = write_moveit_package(target, c)
    assert sorted(p.relative_to(target).as_posix() for p in written) == sorted(files("compact"))
    assert all(
        p.read_text("utf-8") == files("compact")[p.relative_to(target).as_posix()] for p in written
    )
    with pytest.raises(InputError, match="exists and is not empty"):
        write_moveit_package(target, c)
    (target / "mine.txt").write_text("kept")
    write_moveit_package(target, c, force=True)
    assert (target / "mine.txt").read_text() == "kept"
    (tmp_path / "empty").mkdir()
    assert write_moveit_package(tmp_path / "empty", c)
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="is not a folder"):
        write_moveit_package(tmp_path / "file", c)
    with pytest.raises(InputError, match=r"package = 'Bad-Name' is invalid"):
        moveit_files(c, package="Bad-Name")
    with pytest.raises(InputError, match="maintainer e-mail"):
        moveit_files(c, maintainer=("Jane", "jane"))
    assert not (tmp_path / "new").exists()
    with pytest.raises(InputError, match="package"):
        write_moveit_package(tmp_path / "new", c, package="9lives")
    assert not (tmp_path / "new").exists()  # nothing written before the arguments are checked


def test_cli_writes_the_package_and_the_srdf(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    target = tmp_path / "ws" / "src" / "pkg"
    code, out, err = run(
        capsys,
        "export",
        "moveit",
        str(target),
        "--cell",
        "compact",
        "--package",
        "my_moveit_config",
        "--maintainer",
        "Jane Doe <jane@example.com>",
        "--json",
    )
    assert code == 0, err
    payload = json.loads(out)
    assert payload["package"] == "my_moveit_config" and "package.xml" in payload["files"]
    assert (
        '<maintainer email="jane@example.com">Jane Doe</maintainer>'
        in (target / "package.xml").read_text()
    )
    code, _, err = run(capsys, "export", "moveit", str(target), "--cell", "compact")
    assert code == 2 and "exists and is not empty" in err and "--force" in err
    assert len(err.strip().splitlines()) == 1
    code, out, _ = run(capsys, "export", "moveit", "-o", str(target), "--force")
    assert code == 0 and "conebot_default_moveit_config" in out
    s = tmp_path / "c.srdf"
    code, _, _ = run(capsys, "export", "srdf", "--cell", "counter", "-o", str(s))
    assert code == 0 and 'link2="dispenser_bank" reason="Never"' in s.read_text()


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["export", "moveit"], "needs the package's DIR"),
        (["export", "moveit", "a", "b"], "takes one DIR"),
        (["export", "moveit", "a", "-o", "b"], "takes one DIR"),
        (["export", "moveit", "x", "--package", "Bad"], "--package: .*REP 144"),
        (["export", "moveit", "x", "--maintainer", "Jane"], "expected 'NAME <EMAIL>'"),
        (["export", "moveit", "x", "--maintainer", "Jane <jane>"], "--maintainer: .*e-mail"),
        (["export", "urdf", "-o", "x.urdf", "--force"], "--force only applies to export moveit"),
        (["export", "srdf", "-o", "x", "--package", "p"], "--package only applies"),
        (["export", "srdf"], "export srdf needs -o/--output"),
        (["export", "moveit", " "], "DIR: an empty file name"),
    ],
)
def test_usage_errors_exit_2_with_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], match: str
) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2 and re.search(match, err), err
    assert len(err.strip().splitlines()) == 1
