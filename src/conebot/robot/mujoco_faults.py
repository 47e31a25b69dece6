"""The faults a test injects into the MuJoCo twin (:class:`~conebot.robot.mujoco.MujocoDriver`):
what each does to its model, and what clearing them restores.

* ``"stalled"`` (joint): the joint jams where it is; no reading names a stall: the tracking
  error grows (the loop's tracking monitor sees it) and the servo pushing against the jam
  saturates;
* ``"saturated"`` (joint, factor): that motor's torque limit divided by ``factor``;
* ``"lost feedback"`` (frames): the next ``frames`` readings repeat the previous one (its
  time stamp too) with a fault ``(0, "lost feedback")``, for the loop to count
  (:attr:`~conebot.model.cell.DriverParams.lost_frames_max`);
* ``"collision"`` (fixture, center_m): a fixture box moved to ``center_m``, into the path.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from conebot._validate import FloatArray, check_array
from conebot.errors import InputError
from conebot.robot.driver import DOF

INJECTABLE = ("stalled", "saturated", "lost feedback", "collision")
"""What :meth:`MujocoDriver.inject <conebot.robot.mujoco.MujocoDriver.inject>` can do."""


class InjectedFaults:
    """The faults injected into one twin's model, and the limits they changed.

    Args:
        model: The twin's MuJoCo model (torque limits and fixture positions are changed in it).
        fixtures: The names of the fixture boxes that can be moved.
        torque_max: The motors' own torque limits (4,) [N·m].
    """

    def __init__(self, model: Any, fixtures: Iterable[str], torque_max: FloatArray) -> None:
        self.model = model
        self.torque_max = torque_max.copy()
        self.limit = torque_max.copy()
        """The torque limits now (4,) [N·m] (a new array at each change: frames keep theirs)."""
        self.boxes = {name: model.geom(name).id for name in fixtures}
        self.box_pos = {n: model.geom_pos[g].copy() for n, g in self.boxes.items()}
        self.stalled: dict[int, float] = {}
        """The jammed joints (0..3) and where they jammed [rad]."""
        self.lost = 0
        """Readings still to be lost."""

    def inject(
        self,
        kind: str,
        qpos: FloatArray,
        *,
        joint: int,
        factor: float,
        frames: int,
        fixture: str,
        center_m: FloatArray | None,
    ) -> None:
        """Inject ``kind`` (checked by the driver) with the physics at ``qpos``; the arguments
        as :meth:`MujocoDriver.inject <conebot.robot.mujoco.MujocoDriver.inject>`'s.

        Raises:
            InputError: An unknown joint or fixture, or a value out of its range.
        """
        where = "mujoco driver inject"
        if kind in ("stalled", "saturated") and not (isinstance(joint, int) and 1 <= joint <= DOF):
            raise InputError.invalid("joint", joint, f"1..{DOF}", where)
        j = joint - 1
        if kind == "stalled":
            self.stalled[j] = float(qpos[j])
        elif kind == "saturated":
            if not (math.isfinite(factor) and factor >= 1):
                raise InputError.invalid("factor", factor, "finite and ≥ 1", where)
            self.set_limit(j, float(self.torque_max[j]) / factor)
        elif kind == "lost feedback":
            if not (isinstance(frames, int) and frames >= 1):
                raise InputError.invalid("frames", frames, "an integer ≥ 1", where)
            self.lost += frames
        else:
            if fixture not in self.boxes:
                raise InputError.invalid("fixture", fixture, ", ".join(self.boxes) or "none", where)
            c = None if center_m is None else check_array(center_m, 3, "center_m")
            if c is None or c.shape != (3,):
                raise InputError.invalid("center_m", center_m, "3 numbers [m]", where)
            self.model.geom_pos[self.boxes[fixture]] = c

    def clear(self) -> None:
        """Remove every injected fault: joints free, torque limits and fixtures restored."""
        self.stalled.clear()
        self.lost = 0
        for j in range(DOF):
            self.set_limit(j, float(self.torque_max[j]))
        for name, g in self.boxes.items():
            self.model.geom_pos[g] = self.box_pos[name]

    def set_limit(self, j: int, limit: float) -> None:
        """Joint j's torque limit [N·m] from now on."""
        self.limit = self.limit.copy()  # frames in the history keep the clip of their time
        self.limit[j] = limit
        self.model.actuator_forcerange[j] = (-limit, limit)
