"""The cell as a ROS 2 package for MoveIt 2 on ros2_control's mock hardware.

The package (``ament_cmake``, built with ``colcon build``) holds ``package.xml``,
``CMakeLists.txt``, ``config/ROBOT.urdf`` (:func:`~conebot.export.urdf.cell_urdf`),
``config/ROBOT.srdf`` (:func:`~conebot.export.srdf.srdf`), the YAML files MoveIt and
ros2_control read (:mod:`conebot.export.ros2_control`, the IK solver
:data:`KINEMATICS_SOLVER`, Pilz's Cartesian limits: ``moveit_configs_utils`` reads that file at
that path), ``launch/demo.launch.py`` with the launch files it includes (:data:`LAUNCHES`) and
a ``README.md``. ROBOT is the cell's name made a file name (:func:`robot_stem`). Nothing here
needs ROS.

Each file, and what conebot can and cannot check without ROS: ``docs/ros.md``, "The MoveIt
package".
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from conebot._files import atomic_path
from conebot._version import __version__
from conebot.errors import InputError
from conebot.export.frames import JOINT_NAMES
from conebot.export.ros2_control import (
    TRAJECTORY_CONTROLLER,
    joint_limits_yaml,
    ros2_controllers_yaml,
)
from conebot.export.srdf import GROUP, srdf
from conebot.export.urdf import cell_urdf
from conebot.export.yaml_text import dump
from conebot.model.cell import Cell

KINEMATICS_SOLVER = "kdl_kinematics_plugin/KDLKinematicsPlugin"
"""The group's IK plugin (MoveIt's default; conebot's closed-form IK is not a MoveIt plugin)."""
CONTROLLER_MANAGER = "moveit_simple_controller_manager/MoveItSimpleControllerManager"
"""The MoveIt controller manager the package's ``moveit_controllers.yaml`` names."""
IK_SEARCH_RESOLUTION = 0.005
IK_TIMEOUT_S = 0.005
"""KDL's search resolution [rad] and timeout [s] (MoveIt Setup Assistant's defaults)."""
EXEC_DEPENDS = (
    "controller_manager",
    "hardware_interface",
    "joint_state_broadcaster",
    "joint_trajectory_controller",
    "moveit_configs_utils",
    "moveit_kinematics",
    "moveit_planners",
    "moveit_ros_move_group",
    "moveit_ros_visualization",
    "moveit_simple_controller_manager",
    "robot_state_publisher",
    "rviz2",
    "tf2_ros",
    "xacro",
)
"""The ROS 2 packages the demo launch runs (``mock_components`` is in hardware_interface)."""
LAUNCHES = ("demo", "rsp", "move_group", "moveit_rviz", "spawn_controllers", "warehouse_db")
"""The launch files written, ``launch/NAME.launch.py`` each running ``generate_NAME_launch`` of
``moveit_configs_utils.launches``: its ``generate_demo_launch`` includes the others from the
package's own ``launch/`` folder (warehouse_db only with ``db:=true``)."""
PILZ_MAX_TRANS_VEL_MPS = 1.0
PILZ_MAX_TRANS_ACC_MPS2 = 2.25
PILZ_MAX_TRANS_DEC_MPS2 = -5.0
PILZ_MAX_ROT_VEL_RADPS = 1.57
"""The Pilz planner's Cartesian limits (MoveIt Setup Assistant's values; a cell's
``cone_accel_max_mps2`` replaces the acceleration and, negated, the deceleration)."""
DEFAULT_MAINTAINER = ("conebot user", "user@example.com")
"""package.xml's maintainer unless one is given (name, e-mail): replace it with yours."""
LICENSE = "MIT"
_PACKAGE = re.compile(r"^[a-z][a-z0-9_]*$")
_EMAIL = re.compile(r"^[^@\s<>]+@[^@\s<>]+\.[^@\s<>]+$")


def robot_stem(cell: Cell) -> str:
    """The cell's name as a file name: lower case, letters, digits and ``_``.

    Example:
        >>> from conebot.config import load_cell
        >>> robot_stem(load_cell("compact"))
        'compact'
    """
    stem = re.sub(r"[^a-z0-9_]+", "_", cell.name.lower()).strip("_")
    return stem if stem and stem[0].isalpha() else f"cell_{stem}"


def package_name(cell: Cell) -> str:
    """The default package name: ``conebot_ROBOT_moveit_config`` (a valid ROS name, REP 144).

    Example:
        >>> from conebot.config import load_cell
        >>> package_name(load_cell("compact"))
        'conebot_compact_moveit_config'
    """
    return f"conebot_{robot_stem(cell)}_moveit_config"


def check_package(package: str) -> str:
    """The package name, if ROS accepts it (REP 144: lower case, digits, ``_``, a letter first).

    Raises:
        InputError: Naming the rule.

    Example:
        >>> check_package("my_cell_moveit_config")
        'my_cell_moveit_config'
    """
    if not (isinstance(package, str) and _PACKAGE.match(package)):
        raise InputError.invalid(
            "package",
            package,
            "lower-case letters, digits and _, starting with a letter (REP 144)",
            "argument",
        )
    return package


def check_maintainer(name: str, email: str) -> tuple[str, str]:
    """(name, e-mail) for package.xml: a name that is not blank, an address with one ``@``.

    Raises:
        InputError: Naming the bad field.

    Example:
        >>> check_maintainer(" Jane Doe ", "jane@example.com")
        ('Jane Doe', 'jane@example.com')
    """
    if not name.strip() or any(c in name for c in "<>"):
        raise InputError.invalid("maintainer name", name, "a name without < or >", "argument")
    if not _EMAIL.match(email.strip()):
        raise InputError.invalid(
            "maintainer e-mail", email, "an address like jane@example.com", "argument"
        )
    return name.strip(), email.strip()


def _version() -> str:
    """conebot's version as package.xml wants it: three integers."""
    m = re.match(r"^(\d+)\.(\d+)\.(\d+)", __version__)
    return ".".join(m.groups()) if m else "0.0.0"


def _package_xml(cell: Cell, package: str, maintainer: tuple[str, str]) -> str:
    name, email = maintainer
    return "\n".join(
        [
            '<?xml version="1.0"?>',
            '<?xml-model href="http://download.ros.org/schema/package_format3.xsd" '
            'schematypens="http://www.w3.org/2001/XMLSchema"?>',
            '<package format="3">',
            f"  <name>{package}</name>",
            f"  <version>{_version()}</version>",
            f"  <description>MoveIt 2 configuration of conebot cell {escape(repr(cell.name))} on "
            f"ros2_control's mock hardware (written by conebot {__version__})</description>",
            f"  <maintainer email={quoteattr(email)}>{escape(name)}</maintainer>",
            f"  <license>{LICENSE}</license>",
            "  <buildtool_depend>ament_cmake</buildtool_depend>",
            *(f"  <exec_depend>{d}</exec_depend>" for d in EXEC_DEPENDS),
            "  <export>",
            "    <build_type>ament_cmake</build_type>",
            "  </export>",
            "</package>",
            "",
        ]
    )


def _cmake(package: str) -> str:
    return "\n".join(
        [
            "cmake_minimum_required(VERSION 3.22)",
            f"project({package})",
            "",
            "find_package(ament_cmake REQUIRED)",
            "",
            "install(DIRECTORY config launch DESTINATION share/${PROJECT_NAME})",
            "",
            "ament_package()",
            "",
        ]
    )


def _launch(cell: Cell, package: str, name: str) -> str:
    """``launch/NAME.launch.py``: ``generate_NAME_launch`` on the package's own files."""
    stem = robot_stem(cell)
    return "\n".join(
        [
            f'"""MoveIt 2 {name} launch of conebot cell {cell.name!r} on ros2_control\'s mock '
            "hardware.",
            "",
            f"Written by conebot; the demo: ros2 launch {package} demo.launch.py",
            '"""',
            "",
            "from moveit_configs_utils import MoveItConfigsBuilder",
            f"from moveit_configs_utils.launches import generate_{name}_launch",
            "",
            "",
            "def generate_launch_description():",
            "    moveit_config = (",
            f'        MoveItConfigsBuilder("{stem}", package_name="{package}")',
            f'        .robot_description(file_path="config/{stem}.urdf")',
            f'        .robot_description_semantic(file_path="config/{stem}.srdf")',
            '        .robot_description_kinematics(file_path="config/kinematics.yaml")',
            '        .joint_limits(file_path="config/joint_limits.yaml")',
            '        .trajectory_execution(file_path="config/moveit_controllers.yaml")',
            "        .to_moveit_configs()",
            "    )",
            f"    return generate_{name}_launch(moveit_config)",
            "",
        ]
    )


def _pilz(cell: Cell) -> dict[str, dict[str, float]]:
    """``pilz_cartesian_limits.yaml``'s content [m/s, m/s², rad/s]."""
    acc = cell.cone_accel_max_mps2
    return {
        "cartesian_limits": {
            "max_trans_vel": PILZ_MAX_TRANS_VEL_MPS,
            "max_trans_acc": PILZ_MAX_TRANS_ACC_MPS2 if acc is None else float(acc),
            "max_trans_dec": PILZ_MAX_TRANS_DEC_MPS2 if acc is None else -float(acc),
            "max_rot_vel": PILZ_MAX_ROT_VEL_RADPS,
        }
    }


def _readme(cell: Cell, package: str) -> str:
    return "\n".join(
        [
            f"# {package}",
            "",
            f"MoveIt 2 configuration of conebot cell '{cell.name}', written by conebot "
            f"{__version__} (`conebot export moveit`).",
            "",
            "```bash",
            "# in a ROS 2 workspace (Humble or newer), with this folder under src/",
            "colcon build",
            "source install/setup.bash",
            f"ros2 launch {package} demo.launch.py",
            "```",
            "",
            "The robot runs on ros2_control's mock hardware (`mock_components/GenericSystem`); a "
            "real arm needs its driver's plugin in the URDF's `<ros2_control>` block. conebot "
            'checked every file without ROS (see conebot\'s docs, page "ROS 2 and MoveIt"); '
            "the build and the launch were not run by conebot.",
            "",
        ]
    )


def moveit_files(
    cell: Cell, *, package: str | None = None, maintainer: tuple[str, str] = DEFAULT_MAINTAINER
) -> dict[str, str]:
    """The package's files: relative path -> text (see the module docstring).

    Args:
        cell: The cell; its arm needs an inertial model (``[arm.dynamics]``).
        package: The package name (default :func:`package_name`): lower-case letters,
            digits and ``_``, starting with a letter.
        maintainer: package.xml's maintainer: (name, e-mail).

    Returns:
        The files, package.xml first.

    Raises:
        InputError: A bad package name or maintainer, no inertial model, a clashing box name.

    Example:
        >>> from conebot.config import load_cell
        >>> sorted(moveit_files(load_cell("compact")))[:3]
        ['CMakeLists.txt', 'README.md', 'config/compact.srdf']
    """
    package = check_package(package_name(cell) if package is None else package)
    name, email = check_maintainer(*maintainer)
    stem = robot_stem(cell)
    controllers = {
        "moveit_controller_manager": CONTROLLER_MANAGER,
        "moveit_simple_controller_manager": {
            "controller_names": [TRAJECTORY_CONTROLLER],
            TRAJECTORY_CONTROLLER: {
                "type": "FollowJointTrajectory",
                "action_ns": "follow_joint_trajectory",
                "default": True,
                "joints": list(JOINT_NAMES),
            },
        },
    }
    kinematics = {
        GROUP: {
            "kinematics_solver": KINEMATICS_SOLVER,
            "kinematics_solver_search_resolution": IK_SEARCH_RESOLUTION,
            "kinematics_solver_timeout": IK_TIMEOUT_S,
        }
    }
    head = f"conebot {__version__}, cell {cell.name!r}: "
    return {
        "package.xml": _package_xml(cell, package, (name, email)),
        "CMakeLists.txt": _cmake(package),
        f"config/{stem}.urdf": cell_urdf(cell),
        f"config/{stem}.srdf": srdf(cell),
        "config/joint_limits.yaml": joint_limits_yaml(cell.arm),
        "config/kinematics.yaml": dump(
            kinematics, head + f"the IK solver of group {GROUP!r} (MoveIt's KDL plugin)"
        ),
        "config/ros2_controllers.yaml": ros2_controllers_yaml(cell),
        "config/moveit_controllers.yaml": dump(
            controllers, head + "MoveIt sends its trajectories to this controller's action"
        ),
        "config/pilz_cartesian_limits.yaml": dump(
            _pilz(cell), head + "Cartesian limits of the Pilz planner [m/s, m/s^2, rad/s]"
        ),
        **{f"launch/{name}.launch.py": _launch(cell, package, name) for name in LAUNCHES},
        "README.md": _readme(cell, package),
    }


def write_moveit_package(
    folder: str | Path,
    cell: Cell,
    *,
    package: str | None = None,
    maintainer: tuple[str, str] = DEFAULT_MAINTAINER,
    force: bool = False,
) -> list[Path]:
    """Write :func:`moveit_files` into ``folder``, each file atomically.

    Args:
        folder: The package folder: new, empty, or (``force``) one to write into.
        cell: The cell.
        package: The package name (see :func:`moveit_files`).
        maintainer: package.xml's maintainer (name, e-mail).
        force: Write into a folder that is not empty (files conebot does not write stay).

    Returns:
        The paths written.

    Raises:
        InputError: ``folder`` is a file, or not empty without ``force``, cannot be written,
            or a bad argument (see :func:`moveit_files`).
    """
    target = Path(folder)
    files = moveit_files(cell, package=package, maintainer=maintainer)  # every error first
    try:
        exists, is_dir = target.exists(), target.is_dir()
    except OSError as exc:  # a name the system cannot look up (too long, …)
        raise InputError(f"{target}: cannot be written ({exc.strerror})") from None
    if exists and not is_dir:
        raise InputError(f"{target}: exists and is not a folder")
    if is_dir and any(target.iterdir()) and not force:
        raise InputError(
            f"{target}: exists and is not empty; a package goes into a new or "
            "empty folder (or write into it with force)"
        )
    return _write_tree(target, files)


def _write_tree(target: Path, files: Mapping[str, str]) -> list[Path]:
    written = []
    for rel, text in files.items():
        path = target / rel
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"{path.parent}: cannot write ({exc.strerror or exc})") from None
        with atomic_path(path) as tmp:
            tmp.write_text(text, encoding="utf-8")
        written.append(path)
    return written
