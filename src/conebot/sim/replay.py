"""Replaying a plan in MuJoCo: servos, feed-forward, the growing cone, and what happened.

The cell is :func:`conebot.export.mjcf.servo_model` (1 ms step, torque-limited position
servos; the MuJoCo driver runs the same model). Each step the controller of joint j commands

    τ_j = clip(kp·(q_ref − q) + kv·(q̇_ref − q̇) [+ τ_id(q_ref, q̇_ref, q̈_ref, payload)], ±τ_max)

— a position servo, a velocity servo on q̇_ref, and with ``control="ff"`` conebot's inverse
dynamics (:func:`conebot.dynamics.inverse_dynamics`) of the reference; ``"pd"`` leaves it out.
The cone body's mass follows :func:`conebot.dynamics.payload.payload_schedule`.

Measured: per joint the tracking error and the peak command against the limit (and the steps
where the command was clipped), the cone's tilt from the simulated link 4 (frame 4's x axis
out of the horizontal), the TCP's acceleration (``framelinacc``, gravity added back) and every
contact MuJoCo reports, as intervals per pair."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from conebot._validate import FloatArray
from conebot.dynamics.payload import payload_schedule
from conebot.dynamics.rnea import inverse_dynamics, require_dynamics
from conebot.errors import InputError
from conebot.export.mjcf import KP_NM_RAD, KV_NM_S_RAD, TIMESTEP_S, mujoco_module, servo_model
from conebot.model.cell import Cell
from conebot.model.shapes import MovingSphere
from conebot.trajectory.plan import Plan

Control = Literal["ff", "pd"]
CONTROLS = ("ff", "pd")
CONTACT_GAP_S = 0.01
"""Contacts of one pair less than this apart are one interval (bodies bounce) [s]."""
SPILL_TILT_DEG = 2.0
"""conebot's spill model: soft serve slides off when the cone tilts more than this [deg]..."""
ACCEL_SLACK = 0.05
"""...or when the TCP accelerates more than 5 % over the cell's bound."""


@dataclass(frozen=True, slots=True)
class SimContact:
    """An interval in which MuJoCo reports contact between two geoms.

    Attributes:
        geom1: One geom (a link, "cone", a fixture, "floor").
        geom2: The other.
        start_s: First step in contact [s].
        end_s: Last step in contact [s].
        min_distance_m: Deepest penetration (MuJoCo's contact distance, < 0 inside) [m].
    """

    geom1: str
    geom2: str
    start_s: float
    end_s: float
    min_distance_m: float


@dataclass(frozen=True, slots=True)
class SimResult:
    """What happened when the plan was replayed.

    Attributes:
        control: ``"ff"`` or ``"pd"``.
        t: Step times (n,) [s].
        q: Simulated joint angles (n, 4) [rad].
        q_ref: The plan's (n, 4) [rad].
        tau: Commanded (clipped) torques (n, 4) [N·m].
        tilt_deg: The cone's tilt (n,) [deg].
        tcp_accel_mps2: |TCP acceleration| (n,) [m/s²].
        tracking_error_rad: Per joint the largest |q − q_ref| (4,) [rad].
        peak_torque_nm: Per joint the largest |τ| commanded (4,) [N·m].
        torque_limit_nm: The motors' limits (4,) [N·m].
        saturated_steps: Per joint the steps whose command was clipped (4,).
        accel_bound_mps2: The cell's TCP acceleration bound, or None.
        contacts: Every contact interval.
        verdict: ``"served"``, ``"spilled"``, ``"collided"`` or ``"motor saturated"``.
        wall_s: Wall time of the simulation [s].
    """

    control: str
    t: FloatArray
    q: FloatArray
    q_ref: FloatArray
    tau: FloatArray
    tilt_deg: FloatArray
    tcp_accel_mps2: FloatArray
    tracking_error_rad: FloatArray
    peak_torque_nm: FloatArray
    torque_limit_nm: FloatArray
    saturated_steps: tuple[int, ...]
    accel_bound_mps2: float | None
    contacts: tuple[SimContact, ...]
    verdict: str
    wall_s: float

    @property
    def tilt_max_deg(self) -> float:
        """Largest tilt [deg]."""
        return float(np.max(self.tilt_deg))

    @property
    def tcp_accel_max_mps2(self) -> float:
        """Largest TCP acceleration [m/s²]."""
        return float(np.max(self.tcp_accel_mps2))


def _verdict(contacts: int, saturated: bool, tilt: float, accel: float, bound: float | None) -> str:
    if contacts:
        return "collided"
    if tilt > SPILL_TILT_DEG or (bound is not None and accel > bound * (1 + ACCEL_SLACK)):
        return "spilled"
    return "motor saturated" if saturated else "served"


def simulate(
    plan: Plan,
    cell: Cell,
    control: Control = "ff",
    *,
    kp: float = KP_NM_RAD,
    kv: float = KV_NM_S_RAD,
    people: Sequence[MovingSphere] = (),
    progress: Any = None,
) -> SimResult:
    """Replay a plan in MuJoCo at 1 ms (see the module docstring).

    Args:
        plan: The plan.
        cell: Its cell; the arm needs an inertial model.
        control: ``"ff"`` (servos + inverse-dynamics feed-forward) or ``"pd"`` (servos only).
        kp: Position gain of every joint [N·m/rad].
        kv: Velocity gain of every joint [N·m·s/rad].
        people: People as moving spheres (MuJoCo mocap bodies, out of the cell while their
            track does not run); they move as given and push what they meet (the plan is
            not monitored here: see :mod:`conebot.safety`); a contact with one is a collision.
        progress: Optional callable taking the number of steps just done (a progress bar).

    Raises:
        InputError: No MuJoCo, no inertial model, or a bad control or gain.
    """
    import time

    mujoco = mujoco_module()
    dyn = require_dynamics(cell.arm)
    if control not in CONTROLS:
        raise InputError.invalid("control", control, " or ".join(CONTROLS), "argument")
    for name, g in (("kp", kp), ("kv", kv)):
        if not (math.isfinite(g) and g >= 0):
            raise InputError.invalid(name, g, "finite and ≥ 0", "argument")
    t = np.arange(0.0, plan.cycle_time_s + TIMESTEP_S / 2, TIMESTEP_S)
    q_ref, qd_ref, qdd_ref, _ = plan.evaluate(t)
    mass = payload_schedule(plan, dyn.payload, t)
    ff = (
        inverse_dynamics(cell.arm, q_ref, qd_ref, qdd_ref, mass)
        if control == "ff"
        else np.zeros_like(q_ref)
    )
    model = servo_model(cell, float(mass.max()), kp, kv, people)
    away = np.array([0.0, 0.0, -1000.0])
    tracks = [np.where(p.active(t)[:, None], p.position(t), away) for p in people]
    data = mujoco.MjData(model)
    data.qpos[:] = q_ref[0]
    data.qvel[:] = qd_ref[0]
    mujoco.mj_forward(model, data)
    u = ff + kp * q_ref + kv * qd_ref  # the servo's control (servo_model): force = u − kp·q − kv·q̇
    cone = model.body("cone").id
    r2 = 0.4 * dyn.payload.radius**2
    lim = dyn.torque_max
    adr = {n: model.sensor_adr[model.sensor(n).id] for n in ("tcp_acc", "tcp_xaxis")}
    n = t.size
    q, qd = np.empty((n, 4)), np.empty((n, 4))
    acc, xaxis = np.empty((n, 3)), np.empty((n, 3))
    a_acc, a_x = adr["tcp_acc"], adr["tcp_xaxis"]
    hits: dict[tuple[str, str], list[float]] = {}
    names = [model.geom(i).name for i in range(model.ngeom)]
    last_m = -1.0
    start = time.perf_counter()
    for k in range(n):
        if mass[k] != last_m:
            last_m = float(mass[k])
            model.body_mass[cone] = last_m
            model.body_inertia[cone] = r2 * last_m
        q[k], qd[k] = data.qpos, data.qvel
        data.ctrl[:] = u[k]
        for i, track in enumerate(tracks):
            data.mocap_pos[i] = track[k]
        mujoco.mj_step(model, data)  # sensors and contacts: of the state at the step's start
        acc[k], xaxis[k] = data.sensordata[a_acc : a_acc + 3], data.sensordata[a_x : a_x + 3]
        if data.ncon:  # (reading data.contact costs ~0.3 ms: only when there is one)
            for c in data.contact[: data.ncon]:
                pair = tuple(sorted((names[c.geom1], names[c.geom2])))
                h = hits.setdefault(pair, [])  # type: ignore[arg-type]
                h.append(t[k])
                h.append(float(c.dist))
        if progress is not None and k % 1000 == 999:
            progress(1000)
    wall = time.perf_counter() - start
    cmd = u - kp * q - kv * qd
    tau = np.clip(cmd, -lim, lim)
    sat = np.sum(np.abs(cmd) > lim, axis=0)
    tcp_acc = acc + np.asarray(dyn.gravity)
    accel = np.sqrt(np.einsum("ij,ij->i", tcp_acc, tcp_acc))
    tilt = np.degrees(np.abs(np.arcsin(np.clip(xaxis[:, 2], -1.0, 1.0))))
    contacts = _intervals(hits)
    bound = cell.cone_accel_max_mps2
    verdict = _verdict(len(contacts), bool(sat.any()), float(tilt.max()), float(accel.max()), bound)
    return SimResult(
        control,
        t,
        q,
        q_ref,
        tau,
        tilt,
        accel,
        np.max(np.abs(q - q_ref), axis=0),
        np.max(np.abs(tau), axis=0),
        lim,
        tuple(int(s) for s in sat),
        bound,
        contacts,
        verdict,
        wall,
    )


def _intervals(hits: dict[tuple[str, str], list[float]]) -> tuple[SimContact, ...]:
    """Contact steps per pair → intervals (a gap over :data:`CONTACT_GAP_S` starts a new one)."""
    out = []
    for (g1, g2), flat in hits.items():
        times, dist = np.array(flat[0::2]), np.array(flat[1::2])
        cuts = np.flatnonzero(np.diff(times) > CONTACT_GAP_S) + 1
        for tt, dd in zip(np.split(times, cuts), np.split(dist, cuts), strict=True):
            out.append(SimContact(g1, g2, float(tt[0]), float(tt[-1]), float(dd.min())))
    return tuple(sorted(out, key=lambda c: c.start_s))
