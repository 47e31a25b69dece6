"""The cell's SRDF (MoveIt's semantic description): the group, the cone, the stations, the pairs.

* groups ``arm`` (the chain ``base_link`` → ``tcp``) and ``cone``, the end effector on ``tcp``;
* a group state per station (home first), each station's first option (``station.q``);
* the collision pairs MoveIt need not check (``disable_collisions``), between links that have
  collision geometry in :func:`~conebot.export.urdf.cell_urdf`:

  - ``Adjacent``: links no joint moves apart (the fixtures and the floor among themselves,
    link 4 and the cone), links i and i + 1 (they meet at joint i + 1), and link 1 and the
    floor (it stands on it; conebot does not check that pair either);
  - ``Never``: every other pair that :func:`~conebot.collision.apart.prove_apart` proves apart
    over the whole joint box (its lower bound is written beside it in a comment): link 1 and
    a box (a constant distance: link 1's capsule lies on joint 1's axis), and whatever else
    the proof settles. A pair the proof finds touching, or cannot decide, stays checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from conebot._files import atomic_path
from conebot._version import __version__
from conebot.collision.apart import MAX_EVALUATIONS, prove_apart
from conebot.collision.pairs import SHAPES
from conebot.export.frames import JOINT_NAMES, LINK_NAMES, num, xml_comment
from conebot.export.urdf import fixture_links
from conebot.model.cell import Cell

GROUP = "arm"
END_EFFECTOR = "cone"
CHAIN = ("base_link", "tcp")
"""The planning group's chain: base and tip link."""


@dataclass(frozen=True, slots=True)
class DisabledPair:
    """A collision pair MoveIt need not check.

    Attributes:
        link1: A URDF link.
        link2: The other link.
        reason: ``"Adjacent"`` or ``"Never"`` (MoveIt's words).
        note: Why, in words (the proof's bound for ``Never``).
    """

    link1: str
    link2: str
    reason: str
    note: str


def collision_links(cell: Cell) -> dict[str, str]:
    """The URDF links that have collision geometry, each with conebot's name of its shape.

    Example:
        >>> from conebot.config import load_cell
        >>> list(collision_links(load_cell("compact")))
        ['link1', 'link2', 'link3', 'link4', 'cone', 'dispenser', 'wall', 'floor']
    """
    g = cell.geometry
    out = {LINK_NAMES[i]: LINK_NAMES[i] for i in range(4) if g.link_radius[i] > 0}
    if g.cone_radius > 0:
        out["cone"] = "cone"
    out.update({link: name for name, link in fixture_links(cell).items()})
    return out


def _body(shape: str) -> int:
    """The rigid body a shape is on: 0 the base (fixtures), 1..4 link i (the cone on 4)."""
    return 4 if shape == "cone" else (SHAPES.index(shape) + 1 if shape in SHAPES else 0)


def _adjacent(s1: str, s2: str) -> str:
    """Why two shapes are adjacent (see the module docstring), or "" when they are not."""
    b1, b2 = sorted((_body(s1), _body(s2)))
    if b1 == b2:
        return "fixed to each other: no joint moves them apart"
    if b2 == b1 + 1 and "cone" not in (s1, s2) and b1 > 0:
        return f"link {b1} and link {b2} are joined by joint {b2}"
    if {s1, s2} == {"link1", "floor"}:
        return "link 1 stands on the floor (conebot does not check them either)"
    return ""


def disabled_pairs(cell: Cell, *, max_evaluations: int = MAX_EVALUATIONS) -> list[DisabledPair]:
    """The pairs the SRDF disables (see the module docstring), adjacent ones first.

    Args:
        cell: The cell.
        max_evaluations: Budget of each proof (:func:`~conebot.collision.apart.prove_apart`).

    Returns:
        The pairs, in the order of :func:`collision_links`.

    Example:
        >>> from conebot.config import load_cell
        >>> [(p.link1, p.link2) for p in disabled_pairs(load_cell("compact"))
        ...  if p.reason == "Never"]
        [('link1', 'dispenser'), ('link1', 'wall'), ('link2', 'dispenser')]
    """
    links = list(collision_links(cell).items())
    adjacent, never = [], []
    for i, (l1, s1) in enumerate(links):
        for l2, s2 in links[i + 1 :]:
            why = _adjacent(s1, s2)
            if why:
                adjacent.append(DisabledPair(l1, l2, "Adjacent", why))
                continue
            shape, other = (s1, s2) if s1 in SHAPES else (s2, s1)
            proof = prove_apart(cell, shape, other, max_evaluations=max_evaluations)
            if proof.verdict == "apart":
                where = (
                    f"over the joint limits of joints {', '.join(map(str, proof.joints))} "
                    f"({proof.evaluations} sub-boxes; smallest distance found "
                    f"{proof.closest_m:.6g} m)"
                    if proof.joints
                    else "in every configuration (no joint changes it)"
                )
                never.append(
                    DisabledPair(
                        l1,
                        l2,
                        "Never",
                        f"proven apart by conebot: distance >= {proof.lower_bound_m:.6g} m {where}",
                    )
                )
    return adjacent + never


def srdf(cell: Cell, *, pairs: list[DisabledPair] | None = None) -> str:
    """The cell's SRDF document (see the module docstring).

    Args:
        cell: The cell.
        pairs: The disabled pairs (default: :func:`disabled_pairs` of the cell).

    Returns:
        The SRDF text (UTF-8 XML), the robot named as in :func:`~conebot.export.urdf.cell_urdf`.

    Raises:
        InputError: A box name that clashes (:func:`~conebot.export.urdf.fixture_links`).

    Example:
        >>> from conebot.config import load_cell
        >>> "<group_state name=\\"home\\" group=\\"arm\\">" in srdf(load_cell("compact"))
        True
    """
    pairs = disabled_pairs(cell) if pairs is None else pairs
    out = [
        '<?xml version="1.0" encoding="utf-8"?>',
        xml_comment(f"conebot {__version__}: the semantic description of cell {cell.name!r}"),
        f"<robot name={quoteattr(cell.name)}>",
        f'  <group name="{GROUP}">',
        f'    <chain base_link="{CHAIN[0]}" tip_link="{CHAIN[1]}"/>',
        "  </group>",
        f'  <group name="{END_EFFECTOR}">',
        '    <link name="cone"/>',
        "  </group>",
    ]
    names = ["home", *(n for n in cell.stations if n != "home")]
    for name in names:
        q = cell.station(name).q
        out.append(f'  <group_state name={quoteattr(name)} group="{GROUP}">')
        out += [
            f'    <joint name="{j}" value="{num(v)}"/>' for j, v in zip(JOINT_NAMES, q, strict=True)
        ]
        out.append("  </group_state>")
    out.append(
        f'  <end_effector name="{END_EFFECTOR}" parent_link="{CHAIN[1]}" '
        f'group="{END_EFFECTOR}" parent_group="{GROUP}"/>'
    )
    for p in pairs:
        out += [
            "  " + xml_comment(p.note),
            f"  <disable_collisions link1={quoteattr(p.link1)} link2={quoteattr(p.link2)} "
            f'reason="{p.reason}"/>',
        ]
    out += ["</robot>", ""]
    return "\n".join(out)


def write_srdf(path: str | Path, cell: Cell) -> None:
    """Write :func:`srdf` of the cell to ``path`` atomically."""
    text = srdf(cell)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
