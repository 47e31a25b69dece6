"""``[arm.dynamics]`` and ``[arm.payload]``: the inertial model, validated where it was written.

``[arm.dynamics]`` requires ``torque_max_nm`` (each motor's peak joint torque); link masses,
centres of mass and inertias, the gear ratio, rotor inertia and friction are optional.
``[arm.payload]`` gives the empty cone's mass and a portion's (optionally per flavor), the
payload's centre in frame 4 and its sphere's radius. Where no centre of mass or inertia is
given, they are those of the link's capsule (radius from the cell's ``[geometry]
link_radius_m``) of uniform density; see :func:`conebot.model.inertia.capsule_link`.

Every field and its default: ``docs/internals.md``, "Cell and arm files".
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from conebot._validate import FloatArray, reject_unknown, toml_number, toml_vector
from conebot.dynamics.rnea import gravity_torque
from conebot.errors import ConfigError
from conebot.model.arm import Arm
from conebot.model.cell import MAX_FLAVORS, Station
from conebot.model.inertia import (
    DEFAULT_DENSITY_KG_M3,
    DEFAULT_PAYLOAD_RADIUS_M,
    Dynamics,
    LinkInertia,
    Motor,
    Payload,
    capsule_link,
    check_inertia,
)

_DYN_FIELDS = {
    "link_mass_kg": "one number or 4, (0, 1000] [kg]",
    "density_kg_m3": "(0, 25000] [kg/m³]",
    "link_com_m": "4 lists of 3 numbers within ±100 [m]",
    "link_inertia_kgm2": "4 lists [ixx, iyy, izz, ixy, ixz, iyz], positive definite [kg·m²]",
    "torque_max_nm": "one number or 4, (0, 1e5] [N·m]",
    "gear_ratio": "one number or 4, (0, 1e4]",
    "rotor_inertia_kgm2": "one number or 4, 0..10 [kg·m²]",
    "viscous_nm_s_rad": "one number or 4, 0..1e4 [N·m·s/rad]",
    "coulomb_nm": "one number or 4, 0..1e5 [N·m]",
}
_PER_JOINT = {  # field: (default, lower, strict lower, upper)
    "link_mass_kg": (None, 0.0, True, 1000.0),
    "torque_max_nm": (None, 0.0, True, 1e5),
    "gear_ratio": (1.0, 0.0, True, 1e4),
    "rotor_inertia_kgm2": (0.0, 0.0, False, 10.0),
    "viscous_nm_s_rad": (0.0, 0.0, False, 1e4),
    "coulomb_nm": (0.0, 0.0, False, 1e5),
}
_PAYLOAD_FIELDS = {
    "cone_mass_kg": "0..100 [kg]",
    "portion_mass_kg": "0..100 [kg]",
    "portions_kg": "a table of flavor = kg, each 0..100",
    "com_m": "3 numbers within ±10 [m]",
    "radius_m": "(0, 1] [m]",
}
MAX_PAYLOAD_KG = 100.0
MIN_CAPSULE_RADIUS_M = 1e-3
"""A link drawn with radius 0 gets the default inertia of a 1 mm rod (a capsule of radius 0
has no axial inertia)."""


def _per_joint(table: Mapping[str, Any], key: str, where: str) -> FloatArray | None:
    default, lo, strict, hi = _PER_JOINT[key]
    if key not in table and default is None:
        return None
    vals = toml_vector(
        table,
        key,
        4,
        where,
        _DYN_FIELDS[key],
        None if default is None else [default] * 4,
        broadcast=True,
    )
    for j, v in enumerate(vals.tolist()):
        if not ((v > lo if strict else v >= lo) and v <= hi):
            raise ConfigError.invalid(
                key, table[key], _DYN_FIELDS[key], where, why=f"invalid for joint {j + 1} ({v:g})"
            )
    return vals


def _rows(
    table: Mapping[str, Any], key: str, n: int, where: str, limit: float
) -> FloatArray | None:
    """A (4, n) array of finite numbers from a list of 4 lists, or None when absent."""
    if key not in table:
        return None
    raw = table[key]
    allowed = _DYN_FIELDS[key]
    ok = (
        isinstance(raw, list)
        and len(raw) == 4
        and all(
            isinstance(r, list)
            and len(r) == n
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
            for r in raw
        )
    )
    if not ok:
        raise ConfigError.invalid(key, raw, allowed, where)
    out = np.array(raw, dtype=np.float64)
    if not np.all(np.abs(out) <= limit):  # NaN fails too
        raise ConfigError.invalid(key, raw, allowed, where, why="not finite or out of range")
    return out


def dynamics_from_mapping(
    table: Any,
    payload: Any,
    lengths: tuple[float, float, float, float],
    radii: tuple[float, ...],
    where: str,
) -> Dynamics:
    """Build :class:`~conebot.model.inertia.Dynamics` from ``[arm.dynamics]``/``[arm.payload]``.

    Args:
        table: The ``[arm.dynamics]`` table.
        payload: The ``[arm.payload]`` table (``{}`` when absent: no payload).
        lengths: The arm's (d1, a2, a3, a4) [m], for the capsule defaults.
        radii: Capsule radius of links 1..4 [m], for the capsule defaults.
        where: Location prefix of ``[arm]`` in messages (``"cell.toml: arm"``).

    Raises:
        ConfigError: Naming the file, the field, the value as written and what is allowed.
    """
    dwhere, pwhere = f"{where}.dynamics", f"{where}.payload"
    for w, t in ((dwhere, table), (pwhere, payload)):
        if not isinstance(t, Mapping):
            raise ConfigError(f"{w} must be a table, got {t!r}")
    reject_unknown(table, list(_DYN_FIELDS), dwhere)
    if "torque_max_nm" not in table:
        raise ConfigError(
            f"{dwhere}: missing required field torque_max_nm ({_DYN_FIELDS['torque_max_nm']})"
        )
    per = {k: _per_joint(table, k, dwhere) for k in _PER_JOINT}
    density = toml_number(
        table, "density_kg_m3", dwhere, _DYN_FIELDS["density_kg_m3"], DEFAULT_DENSITY_KG_M3
    )
    if not 0 < density <= 25000:
        raise ConfigError.invalid(
            "density_kg_m3", table["density_kg_m3"], _DYN_FIELDS["density_kg_m3"], dwhere
        )
    com = _rows(table, "link_com_m", 3, dwhere, 100.0)
    inertia = _rows(table, "link_inertia_kgm2", 6, dwhere, 1e6)
    masses = per["link_mass_kg"]
    links = []
    d1, a2, a3, a4 = lengths
    for i, a in enumerate((0.0, a2, a3, a4)):
        lw = f"{dwhere} (link {i + 1})"
        r = max(radii[i], MIN_CAPSULE_RADIUS_M)
        base = capsule_link(i, d1, a, r, density, None if masses is None else float(masses[i]), lw)
        c = base.com if com is None else (float(com[i, 0]), float(com[i, 1]), float(com[i, 2]))
        inn = base.inertia
        if inertia is not None:
            row = [float(x) for x in inertia[i]]
            inn = (row[0], row[1], row[2], row[3], row[4], row[5])
            check_inertia(
                _matrix(inn), table["link_inertia_kgm2"][i], dwhere, f"link_inertia_kgm2[{i}]"
            )
        links.append(LinkInertia(base.mass, c, inn, lw))
    v = {k: [float(x) for x in a] for k, a in per.items() if a is not None}
    motors = tuple(
        Motor(
            v["torque_max_nm"][j],
            v["gear_ratio"][j],
            v["rotor_inertia_kgm2"][j],
            v["viscous_nm_s_rad"][j],
            v["coulomb_nm"][j],
            f"{dwhere} (joint {j + 1})",
        )
        for j in range(4)
    )
    return Dynamics(
        (links[0], links[1], links[2], links[3]),
        (motors[0], motors[1], motors[2], motors[3]),
        payload_from_mapping(payload, pwhere),
    )


def _matrix(i6: tuple[float, ...]) -> FloatArray:
    ixx, iyy, izz, ixy, ixz, iyz = i6
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _mass(table: Mapping[str, Any], key: str, where: str, value: Any = None) -> float:
    allowed = _PAYLOAD_FIELDS.get(key, "0..100 [kg]")
    v = toml_number({key: value} if value is not None else table, key, where, allowed, 0.0)
    if not 0 <= v <= MAX_PAYLOAD_KG:
        raise ConfigError.invalid(key, table[key] if value is None else value, allowed, where)
    return v


def payload_from_mapping(table: Mapping[str, Any], where: str) -> Payload:
    """Read ``[arm.payload]`` (see the module docstring); ``{}`` gives no payload.

    Raises:
        ConfigError: Naming the field, the value as written and what is allowed.
    """
    reject_unknown(table, list(_PAYLOAD_FIELDS), where)
    portions_raw = table.get("portions_kg", {})
    if not isinstance(portions_raw, Mapping):
        raise ConfigError.invalid(
            "portions_kg", portions_raw, _PAYLOAD_FIELDS["portions_kg"], where
        )
    portions = tuple(
        (
            " ".join(str(f).split()).lower(),
            _mass(portions_raw, f"portions_kg.{f}", where, portions_raw[f]),
        )
        for f in portions_raw
    )
    com = toml_vector(table, "com_m", 3, where, _PAYLOAD_FIELDS["com_m"], [0.0] * 3)
    if not np.all(np.abs(com) <= 10.0):
        raise ConfigError.invalid("com_m", table["com_m"], _PAYLOAD_FIELDS["com_m"], where)
    radius = toml_number(
        table, "radius_m", where, _PAYLOAD_FIELDS["radius_m"], DEFAULT_PAYLOAD_RADIUS_M
    )
    if not 0 < radius <= 1.0:
        raise ConfigError.invalid("radius_m", table["radius_m"], _PAYLOAD_FIELDS["radius_m"], where)
    return Payload(
        _mass(table, "cone_mass_kg", where),
        _mass(table, "portion_mass_kg", where),
        portions,
        (float(com[0]), float(com[1]), float(com[2])),
        radius,
        where,
    )


def check_portions(dyn: Dynamics | None, menu: tuple[str, ...], where: str) -> None:
    """Every flavor named in ``portions_kg`` must be on the menu.

    Raises:
        ConfigError: Naming the flavor and the menu.
    """
    if dyn is None:
        return
    for flavor, _ in dyn.payload.portions:
        if flavor not in menu:
            raise ConfigError(
                f"{where}: arm.payload.portions_kg names {flavor!r}, which is not "
                f"on the menu; menu: {', '.join(menu)}"
            )


def hold_station(arm: Arm, station: Station, menu: tuple[str, ...], where: str) -> Station:
    """The station's options at which the motors can hold the arm still with the heaviest
    payload it can carry there: none at home, the empty cone at the cone station, the cone
    with :data:`~conebot.model.cell.MAX_FLAVORS` of the heaviest portion elsewhere
    (gravity plus Coulomb friction, which a motor must also overcome to start moving).

    Raises:
        ConfigError: No option can be held: names the joint, the torque needed and the limit.
    """
    dyn = arm.dynamics
    if dyn is None:
        return station
    pl = dyn.payload
    heaviest = max((pl.portion(f) for f in menu), default=0.0)
    mass = {"home": 0.0, "cone": pl.cone_mass}.get(
        station.name, pl.cone_mass + MAX_FLAVORS * heaviest
    )
    tau = np.abs(gravity_torque(arm, station.options, mass)) + [m.coulomb for m in dyn.motors]
    ratio = tau / dyn.torque_max
    keep = [k for k in range(len(station.options)) if np.all(ratio[k] <= 1.0)]
    if not keep:
        k = int(np.argmin(ratio.max(axis=1)))  # the least demanding option, its worst joint
        j = int(np.argmax(ratio[k]))
        raise ConfigError(
            f"{where}: the motors cannot hold the arm here: joint {j + 1} needs "
            f"{tau[k, j]:.4g} N·m (gravity with a {mass:.4g} kg payload, and "
            f"Coulomb friction), over its limit {dyn.torque_max[j]:g} N·m "
            f"(arm.dynamics.torque_max_nm)"
        )
    return replace(
        station, options=station.options[keep], branches=tuple(station.branches[k] for k in keep)
    )
