"""What the operator's 3-D view draws beside the executor's snapshot: the cell's fixtures
(sent once), and live the commanded arm, the people with their protective distance S_p and
the current order's planned TCP path.

JavaScript has no forward kinematics, so the server sends points: the joint origins and the
TCP of a configuration, (6, 3) [m], base frame, z up. Everything here is computed from public
state (the snapshot, the people feed, the planner's cache) and never plans: a path is drawn
only for a plan the executor already has.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from conebot.model.arm import Arm
from conebot.model.cell import Cell
from conebot.model.kinematics import joint_origins, tcp_position
from conebot.shop.orders import Order
from conebot.shop.service import Shop
from conebot.trajectory.plan import Plan

PATH_SAMPLES = 160
"""TCP points of a drawn plan path (the cycle sampled evenly in time)."""
REPLAY_HZ = 20.0
"""Arm frames per second of plan time in a replay [1/s]."""
REPLAY_MAX_FRAMES = 2000
"""At most this many frames in a replay (a long cycle is sampled more coarsely)."""


def arm_points(arm: Arm, q: Any) -> list[list[float]] | None:
    """Joint origins 0..4 and the TCP of ``q`` (4,) [rad], as a (6, 3) list [m] (None: no q).

    Example:
        >>> from conebot import seed_arm
        >>> len(arm_points(seed_arm(), [0, 0, 0, 0])), arm_points(seed_arm(), None)
        (6, None)
    """
    if q is None:
        return None
    qa = np.asarray(q, dtype=np.float64)
    pts: list[list[float]] = np.vstack([joint_origins(arm, qa), tcp_position(arm, qa)]).tolist()
    return pts


def fixtures(cell: Cell) -> dict[str, Any]:
    """The cell's static scene: boxes (center, half extents [m], rotation: box axes as
    columns), the floor height [m] (None: no floor), link and cone radii [m], the stations'
    first-option TCP positions [m] (names for the view's labels)."""
    g = cell.geometry
    floor = None
    if g.floor is not None and abs(float(g.floor.normal[2])) > 0.99:
        floor = float(g.floor.offset) / float(g.floor.normal[2])
    stations = [
        {"name": name, "tcp_m": tcp_position(cell.arm, st.options[0]).tolist()}
        for name, st in cell.stations.items()
        if len(st.options)
    ]
    return {
        "boxes": [
            {
                "name": b.name,
                "center": np.asarray(b.center).tolist(),
                "half": np.asarray(b.half).tolist(),
                "rotation": np.asarray(b.rotation).tolist(),
            }
            for b in g.boxes
        ],
        "floor_z_m": floor,
        "link_radius_m": list(g.link_radius),
        "cone_radius_m": g.cone_radius,
        "stations": stations,
    }


class SceneView:
    """The live additions to the operator's arm snapshot, with the current path cached.

    Args:
        shop: The shop whose executor, feed and planner are read.
    """

    def __init__(self, shop: Shop) -> None:
        self.shop = shop
        self._lock = threading.Lock()
        self._paths: dict[tuple[str, ...], list[list[float]]] = {}

    def arm(self) -> dict[str, Any]:
        """The executor's snapshot plus ``points_cmd_m`` (the commanded arm's points),
        ``people`` (name, center [m], radius [m], as the feed's newest frame has them; the
        snapshot's ``protective_m`` is the binding person's S_p) and ``path_m`` (the current
        order's planned TCP path, (N, 3) [m]; empty when idle)."""
        shop = self.shop
        snap = shop.executor.snapshot()
        snap["points_cmd_m"] = arm_points(shop.cell.arm, snap.get("q_cmd_rad"))
        frame = shop.feed.latest()
        people = []
        if frame is not None:
            for name, c, r in zip(frame.names, frame.centers, frame.radii, strict=True):
                people.append({"name": name, "center": np.asarray(c).tolist(), "radius": float(r)})
        snap["people"] = people
        cur = shop.executor.current
        snap["path_m"] = [] if cur is None else self.path(tuple(cur.flavors))
        return snap

    def path(self, flavors: tuple[str, ...]) -> list[list[float]]:
        """The planned TCP path of an order of these flavors, if the planner has its plan
        (never planned here: an order not yet planned has no path to draw)."""
        with self._lock:
            hit = self._paths.get(flavors)
        if hit is not None:
            return hit
        plan = self.shop.planner.cached(flavors)
        if plan is None:
            return []
        pts = plan_path(self.shop.cell.arm, plan)
        with self._lock:
            self._paths[flavors] = pts
        return pts


def plan_path(arm: Arm, plan: Plan, n: int = PATH_SAMPLES) -> list[list[float]]:
    """The TCP along a plan, ``n`` points evenly in time, as an (n, 3) list [m]."""
    q = plan.evaluate(np.linspace(0.0, plan.cycle_time_s, n))[0]
    pts: list[list[float]] = np.round(tcp_position(arm, q), 5).tolist()
    return pts


def replay(shop: Shop, order: Order) -> dict[str, Any]:
    """A past order as the 3-D view replays it: ``order`` (public fields), ``events`` (its log,
    oldest first), ``plan_t_s`` (plan time of each frame [s]), ``points_m`` (the arm at each
    frame, (N, 6, 3) [m]), ``path_m`` (the TCP path) and ``timing``: (cycle time [s], plan time
    σ [s]) knots from its SSM events — linear between knots, rate 1 after the last — so the
    replay slows and stops where the arm did.

    The plan is the planner's for the order's flavors (cached, or planned again: planning is
    deterministic for a cell, and its cycle time is checked against the order's stored one).
    An order that never started has no plan to replay: empty frames.
    """
    events = shop.store.events(0, order_id=order.id, limit=5000)
    out: dict[str, Any] = {
        "order": order.public(),
        "events": events,
        "plan_t_s": [],
        "points_m": [],
        "path_m": [],
        "timing": [],
        "cycle_s": None,
    }
    if order.started_at is None:
        return out
    plan = shop.planner.plan(tuple(order.flavors))
    cyc = plan.cycle_time_s
    n = int(min(REPLAY_MAX_FRAMES, max(2, np.ceil(cyc * REPLAY_HZ) + 1)))
    t = np.linspace(0.0, cyc, n)
    q = plan.evaluate(t)[0]
    arm = shop.cell.arm
    pts = np.concatenate([joint_origins(arm, q), tcp_position(arm, q)[..., None, :]], axis=-2)
    knots = [(0.0, 0.0)]
    for e in events:
        if e["kind"] == "ssm" and e.get("cycle_t_s") is not None:
            knots.append((float(e["cycle_t_s"]), min(float(e["plan_time_s"]), cyc)))
    last_t, last_s = knots[-1]
    knots.append((last_t + (cyc - last_s), cyc))
    out.update(
        plan_t_s=np.round(t, 4).tolist(),
        points_m=np.round(pts, 5).tolist(),
        path_m=plan_path(arm, plan),
        timing=knots,
        cycle_s=cyc,
        stored_cycle_s=order.cycle_s,
    )
    return out
