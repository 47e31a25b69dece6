"""The robot description for ROS 2 on every shipped cell: check_urdf, yourdfpy and pinocchio read
the URDF; every collision element has a visual twin; coal measures conebot's own distances on
its collision geometry; the <ros2_control> block, joint_limits.yaml and the SRDF say what the
cell says (read back with xml.etree, PyYAML and pinocchio's SRDF reader). The checkers are
shown to fail on doctored files."""

from __future__ import annotations

import functools
import io
import math
import re
import shutil
import subprocess
import tomllib
import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from conebot.collision.apart import pair_distance, prove_apart
from conebot.config import load_cell
from conebot.export.frames import JOINT_NAMES
from conebot.export.ros2_control import joint_limits_yaml
from conebot.export.srdf import collision_links, disabled_pairs, srdf
from conebot.export.urdf import cell_urdf, fixture_links
from conebot.model.cell import Cell
from conebot.model.kinematics import frames
from conebot.planning import plan_order

CELLS = ("compact", "counter", "default")
LIMIT_KEYS = {
    "has_position_limits",
    "min_position",
    "max_position",
    "has_velocity_limits",
    "max_velocity",
    "has_acceleration_limits",
    "max_acceleration",
    "has_jerk_limits",
    "max_jerk",
    "has_effort_limits",
    "max_effort",
}
"""ros2_control's joint_limits parameters (joint_limits::declare_parameters) MoveIt reads."""


@functools.cache
def cell(name: str) -> Cell:
    return load_cell(name)


@functools.cache
def urdf_text(name: str) -> str:
    return cell_urdf(cell(name))


@functools.cache
def srdf_text(name: str) -> str:
    return srdf(cell(name))


def _configs(c: Cell, n: int, seed: int) -> np.ndarray:
    lim = c.arm.limits
    out: np.ndarray = np.random.default_rng(seed).uniform(
        lim.position_min, lim.position_max, (n, 4)
    )
    return out


# --- checkers (each shown to fail below) -----------------------------------------------------


def visual_problems(text: str) -> list[str]:
    """Links whose visuals are not their collisions (shape, size, origin) or have no colour."""
    yourdfpy = pytest.importorskip("yourdfpy")
    robot = yourdfpy.URDF.load(
        io.BytesIO(text.encode()), build_scene_graph=False, load_meshes=False
    ).robot
    colours = {m.name: m.color for m in robot.materials}

    def key(e: Any) -> tuple[Any, ...]:
        g = e.geometry
        size = (
            ("box", *g.box.size)
            if g.box is not None
            else ("cylinder", g.cylinder.radius, g.cylinder.length)
            if g.cylinder is not None
            else ("sphere", g.sphere.radius)
        )
        return (*size, *np.round(e.origin, 12).ravel().tolist())

    out = []
    for link in robot.links:
        if sorted(map(key, link.visuals)) != sorted(map(key, link.collisions)):
            out.append(f"{link.name}: visuals differ from collisions")
        for v in link.visuals:
            rgba = colours.get(v.material.name) if v.material is not None else None
            if rgba is None or len(rgba.rgba) != 4:
                out.append(f"{link.name}: a visual without a colour")
    return out


def ros2_control_problems(text: str, c: Cell) -> list[str]:
    """What the <ros2_control> block gets wrong about the URDF's joints and the cell."""
    root = ET.fromstring(text)
    revolute = [j.get("name") for j in root.findall("joint") if j.get("type") == "revolute"]
    blocks = root.findall("ros2_control")
    if len(blocks) != 1:
        return [f"{len(blocks)} <ros2_control> blocks"]
    b = blocks[0]
    out = []
    plugin = b.findtext("hardware/plugin")
    if b.get("type") != "system" or plugin != "mock_components/GenericSystem":
        out.append("not a system on mock_components/GenericSystem")
    joints = b.findall("joint")
    if [j.get("name") for j in joints] != revolute or revolute != list(JOINT_NAMES):
        out.append(f"joints {[j.get('name') for j in joints]}, URDF has {revolute}")
    lim, home = c.arm.limits, c.station("home").q
    for k, j in enumerate(joints):
        cmd = [e.get("name") for e in j.findall("command_interface")]
        state = [e.get("name") for e in j.findall("state_interface")]
        if cmd != ["position"] or state != ["position", "velocity"]:
            out.append(f"{j.get('name')}: command {cmd}, state {state}")
            continue
        p = {e.get("name"): float(e.text or "nan") for e in j.findall("command_interface/param")}
        if p != {"min": lim.position_min[k], "max": lim.position_max[k]}:
            out.append(f"{j.get('name')}: command bounds {p}")
        start = j.find("state_interface[@name='position']/param[@name='initial_value']")
        if start is None or float(start.text or "nan") != home[k]:
            out.append(f"{j.get('name')}: does not start at home")
    return out


def srdf_problems(semantic: str, text: str) -> list[str]:
    """Link and joint names the SRDF uses that the URDF lacks."""
    root, robot = ET.fromstring(semantic), ET.fromstring(text)
    links = {e.get("name") for e in robot.findall("link")}
    joints = {e.get("name") for e in robot.findall("joint")}
    attrs = ("link1", "link2", "base_link", "tip_link", "parent_link")
    used = [e.get(a) for e in root.iter() for a in attrs if e.get(a) is not None]
    used += [e.get("name") for e in root.findall("group/link")]
    out = [f"link {n}" for n in used if n not in links]
    out += [
        f"joint {j.get('name')}"
        for j in root.findall("group_state/joint")
        if j.get("name") not in joints
    ]
    if root.get("name") != robot.get("name"):
        out.append("robot names differ")
    return out


def test_the_checkers_find_a_missing_visual_a_wrong_joint_and_a_wrong_name() -> None:
    text, c = urdf_text("compact"), cell("compact")
    no_visuals = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    assert any("visuals differ" in p for p in visual_problems(no_visuals))
    uncoloured = text.replace(
        '<material name="conebot_cone"><color rgba="0.95 0.85 0.6 1.0"/></material>', ""
    )
    assert uncoloured != text and visual_problems(uncoloured) == ["cone: a visual without a colour"]
    renamed = text.replace('<joint name="joint3">', '<joint name="joint_3">')
    assert renamed != text and ros2_control_problems(renamed, c)
    assert ros2_control_problems(text.replace('velocity">', 'effort">'), c)
    bad = srdf_text("compact").replace('link2="dispenser"', 'link2="dispensr"')
    assert set(srdf_problems(bad, text)) == {"link dispensr"}
    bad = srdf_text("compact").replace('<joint name="joint4"', '<joint name="joint5"', 1)
    assert srdf_problems(bad, text) == ["joint joint5"]


# --- the URDF --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", CELLS)
def test_check_urdf_accepts_every_shipped_cell(name: str, tmp_path: Path) -> None:
    if shutil.which("check_urdf") is None:
        pytest.skip("check_urdf (Debian's liburdfdom-tools) is not installed")
    p = tmp_path / f"{name}.urdf"
    p.write_text(urdf_text(name), encoding="utf-8")
    run = subprocess.run(["check_urdf", str(p)], capture_output=True, text=True, check=False)
    assert run.returncode == 0, run.stderr
    assert "Successfully Parsed XML" in run.stdout and "root Link: world" in run.stdout
    children = re.findall(r"child\(\d+\):\s+(\S+)", run.stdout)
    assert set(fixture_links(cell(name)).values()) <= set(children)


@pytest.mark.parametrize("name", CELLS)
def test_every_collision_has_a_coloured_visual_twin(name: str) -> None:
    assert visual_problems(urdf_text(name)) == []
    root = ET.fromstring(urdf_text(name))
    with_geometry = {e.get("name") for e in root.findall("link") if e.find("collision") is not None}
    assert with_geometry == set(collision_links(cell(name)))


@pytest.mark.parametrize("name", CELLS)
def test_pinocchio_fk_of_the_cell_description_is_conebots(name: str) -> None:
    pin = pytest.importorskip("pinocchio")
    c = cell(name)
    model = pin.buildModelFromXML(urdf_text(name))
    data = model.createData()
    assert [model.names[i] for i in range(1, 5)] == list(JOINT_NAMES)
    tcp = model.getFrameId("tcp")
    Q = _configs(c, 200, 5)
    F = frames(c.arm, Q)
    worst = 0.0
    for q, Fq in zip(Q, F, strict=True):
        pin.framesForwardKinematics(model, data, q)
        worst = max(worst, float(np.max(np.abs(data.oMf[tcp].homogeneous - Fq[4]))))
    assert worst <= 1e-12
    limit = ET.fromstring(urdf_text(name)).findall("joint/limit")
    dyn = c.arm.dynamics
    assert dyn is not None
    assert [float(e.get("effort", "nan")) for e in limit] == [m.torque_max for m in dyn.motors]
    assert [float(e.get("velocity", "nan")) for e in limit] == [
        v if math.isfinite(v) else 1e6 for v in c.arm.limits.velocity
    ]


class Coal:
    """The cell's URDF collision geometry in pinocchio, measured by coal, pair by pair."""

    def __init__(self, name: str, tmp: Path) -> None:
        self.pin = pin = pytest.importorskip("pinocchio")
        path = tmp / f"{name}.urdf"
        path.write_text(urdf_text(name), encoding="utf-8")
        (tmp / f"{name}.srdf").write_text(srdf_text(name), encoding="utf-8")
        self.model = pin.buildModelFromUrdf(str(path))
        self.geom = pin.buildGeomFromUrdf(self.model, str(path), pin.GeometryType.COLLISION)
        self.data = self.model.createData()
        self.link = [self.model.frames[o.parentFrame].name for o in self.geom.geometryObjects]

    def distance(self, a: str, b: str, q: np.ndarray) -> float:
        """The distance between two links (the least over their pieces) at q [m]."""
        pin = self.pin
        gm = self.geom.copy()
        gm.removeAllCollisionPairs()
        for i, la in enumerate(self.link):
            for j, lb in enumerate(self.link):
                if la == a and lb == b:
                    gm.addCollisionPair(pin.CollisionPair(i, j))
        gd = pin.GeometryData(gm)
        pin.computeDistances(self.model, self.data, gm, gd, q)
        return min(r.min_distance for r in gd.distanceResults)


@pytest.mark.parametrize("name", CELLS)
def test_coal_measures_conebots_distances_on_the_urdf_geometry(name: str, tmp_path: Path) -> None:
    """Capsules as cylinder + spheres, the cone's sphere, the boxes and the floor slab: where
    conebot's distance is positive coal's equals it, where negative coal finds contact."""
    coal = Coal(name, tmp_path)
    c = cell(name)
    link = {v: k for k, v in collision_links(c).items()}
    pairs = [("link4", "link1"), ("cone", "link1"), ("link3", "link1"), ("cone", "link2")]
    pairs += [(s, f) for s in ("link2", "link3", "link4", "cone") for f in fixture_links(c)]
    compared = 0
    for q in _configs(c, 25, 6):
        for shape, other in pairs:
            d = float(pair_distance(c, shape, other)(q[None])[0])
            dc = coal.distance(link[shape], link[other], q)
            if d > 1e-3:
                assert dc == pytest.approx(d, abs=1e-6), (shape, other, q)
                compared += 1
            elif d < -1e-3:
                assert dc <= 0, (shape, other, q)
    assert compared >= 100


# --- the ros2_control block and the limits ---------------------------------------------------


@pytest.mark.parametrize("name", CELLS)
def test_the_ros2_control_block_runs_the_four_joints_on_the_mock(name: str) -> None:
    assert ros2_control_problems(urdf_text(name), cell(name)) == []


def _toml(name: str) -> dict[str, Any]:
    raw = resources.files("conebot.data").joinpath(f"{name}.toml").read_text("utf-8")
    arm: dict[str, Any] = tomllib.loads(raw)["arm"]
    return arm


@pytest.mark.parametrize("name", CELLS)
def test_joint_limits_yaml_is_the_cell_file_in_si_units(name: str) -> None:
    """Against the TOML itself (degrees, read here): rad, rad/s, rad/s², rad/s³, N·m."""
    yaml = pytest.importorskip("yaml")
    y = yaml.safe_load(joint_limits_yaml(cell(name).arm))
    t = _toml(name)
    assert y["default_velocity_scaling_factor"] == y["default_acceleration_scaling_factor"] == 1
    assert list(y["joint_limits"]) == list(JOINT_NAMES)
    torque = t["dynamics"]["torque_max_nm"]
    for j, entry in enumerate(y["joint_limits"].values()):
        assert set(entry) == LIMIT_KEYS
        assert entry["min_position"] == pytest.approx(math.radians(t.get("position_min_deg", -180)))
        assert entry["max_position"] == pytest.approx(math.radians(t.get("position_max_deg", 180)))
        assert entry["max_acceleration"] == pytest.approx(
            math.radians(t["acceleration_max_deg_s2"])
        )
        for key, field in (("velocity", "velocity_max_deg_s"), ("jerk", "jerk_max_deg_s3")):
            assert entry[f"has_{key}_limits"] is (field in t)
            expected = math.radians(t[field]) if field in t else 0.0
            assert entry[f"max_{key}"] == pytest.approx(expected)
        assert entry["has_position_limits"] and entry["has_acceleration_limits"]
        assert entry["has_effort_limits"] and entry["max_effort"] == torque[j]


# --- the SRDF --------------------------------------------------------------------------------


def _adjacent(text: str) -> set[frozenset[str]]:
    """Pairs of links with geometry joined by a joint, looking through links without geometry
    (MoveIt Setup Assistant's 'Adjacent'), from the URDF tree alone."""
    root = ET.fromstring(text)
    solid = {e.get("name") for e in root.findall("link") if e.find("collision") is not None}
    nbr: dict[str, set[str]] = {}
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        assert parent is not None and child is not None
        p, ch = parent.get("link", ""), child.get("link", "")
        nbr.setdefault(p, set()).add(ch)
        nbr.setdefault(ch, set()).add(p)
    out = set()
    for start in solid:
        todo, seen = list(nbr.get(start, ())), {start}
        while todo:
            n = todo.pop()
            if n in seen:
                continue
            seen.add(n)
            if n in solid:
                out.add(frozenset((start, n)))
            else:
                todo += nbr.get(n, set())
    return out


@pytest.mark.parametrize("name", CELLS)
def test_the_srdf_names_what_the_urdf_has_and_disables_every_adjacent_pair(name: str) -> None:
    semantic, text = srdf_text(name), urdf_text(name)
    assert srdf_problems(semantic, text) == []
    root = ET.fromstring(semantic)
    c = cell(name)
    states = {s.get("name"): s for s in root.findall("group_state")}
    assert list(states) == ["home", *(n for n in c.stations if n != "home")]
    for st, e in states.items():
        assert e.get("group") == "arm"
        joints = [(j.get("name"), float(j.get("value", "nan"))) for j in e.findall("joint")]
        assert joints == list(zip(JOINT_NAMES, c.station(st).q.tolist(), strict=True))
    ee = root.find("end_effector")
    assert ee is not None and (ee.get("group"), ee.get("parent_link")) == ("cone", "tcp")
    off = {
        frozenset((e.get("link1"), e.get("link2"))): e.get("reason")
        for e in root.findall("disable_collisions")
    }
    assert _adjacent(text) <= set(off)
    assert frozenset(("link1", "link2")) in off
    assert frozenset(("link3", "cone")) not in off  # the cone folds back onto link 3
    assert set(off.values()) <= {"Adjacent", "Never"}


@pytest.mark.parametrize("name", CELLS)
def test_pinocchio_reads_the_srdf_and_nothing_it_enables_is_hit_at_the_stations(
    name: str, tmp_path: Path
) -> None:
    """pinocchio's SRDF reader: the group states, the disabled pairs; at each station and
    along a three-flavor cycle no pair left enabled touches (coal)."""
    coal = Coal(name, tmp_path)
    pin, c = coal.pin, cell(name)
    pin.loadReferenceConfigurations(coal.model, str(tmp_path / f"{name}.srdf"))
    refs = {e.key(): np.array(e.data()) for e in coal.model.referenceConfigurations}
    assert set(refs) == set(c.stations)
    for st, q in refs.items():
        np.testing.assert_array_equal(q, c.station(st).q)
    geom = coal.geom.copy()
    geom.addAllCollisionPairs()
    before = len(geom.collisionPairs)
    pin.removeCollisionPairs(coal.model, geom, str(tmp_path / f"{name}.srdf"))
    assert len(geom.collisionPairs) < before
    gd = pin.GeometryData(geom)
    plan = plan_order(list(c.menu), c)
    Q = [*refs.values(), *plan.positions(np.linspace(0, plan.cycle_time_s, 150))]
    for q in Q:
        assert not pin.computeCollisions(coal.model, coal.data, geom, gd, q, True), q


@pytest.mark.parametrize("name", CELLS)
def test_pairs_left_enabled_can_touch_and_pairs_disabled_as_never_stay_apart(
    name: str, tmp_path: Path
) -> None:
    """Every robot pair the SRDF keeps that the proof says touches does touch at its witness
    (coal); every 'Never' pair stays above its proven bound on random configurations."""
    coal = Coal(name, tmp_path)
    c = cell(name)
    shape_of = collision_links(c)
    off = {frozenset((p.link1, p.link2)): p for p in disabled_pairs(c)}
    links = list(shape_of)
    touched = 0
    for i, a in enumerate(links):
        for b in links[i + 1 :]:
            sa, sb = shape_of[a], shape_of[b]
            if frozenset((a, b)) in off or sa not in ("link1", "link2", "link3", "link4", "cone"):
                continue
            proof = prove_apart(c, sa, sb)
            assert proof.verdict == "touches", (a, b)
            assert coal.distance(a, b, proof.closest_q) <= 1e-9, (a, b)
            touched += 1
    assert touched >= 6  # the self pairs that are not adjacent, at least
    for key, p in off.items():
        if p.reason != "Never":
            continue
        bound = float(re.search(r">= (\S+) m", p.note).group(1))  # type: ignore[union-attr]
        worst = min(coal.distance(p.link1, p.link2, q) for q in _configs(c, 300, 7))
        assert worst >= bound - 1e-6, key
