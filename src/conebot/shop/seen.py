"""The people the executor's control loop sees now: the feed's newest frame, each person's
radius grown by how far they may have walked since the camera saw them, or a reason to stop."""

from __future__ import annotations

import numpy as np

from conebot._validate import FloatArray
from conebot.model.cell import SsmParams
from conebot.robot.loop import People
from conebot.safety.ssm import STALE
from conebot.shop.people import Frame, PeopleFeed


def grown_by_age(frame: Frame, params: SsmParams, now: float) -> FloatArray:
    """How far each person may have moved since the frame was seen [m], (K,).

    A frame is a snapshot: until the next one, a person seen at p is anywhere within v_h·age
    of p, v_h the larger of the model's near speed and their own measured speed (plus
    ``speed_uncertainty_mps``). Growing the radii by it keeps the monitor's guarantee between
    frames (the rule itself assumes positions that move continuously).
    """
    age = max(0.0, now - frame.t)
    vh = np.maximum(
        max(params.human_speed_mps, params.human_speed_near_mps),
        np.asarray(frame.speeds) + params.speed_uncertainty_mps,
    )
    out: FloatArray = vh * age
    return out


def seen_people(feed: PeopleFeed, params: SsmParams, now: float) -> People:
    """What the loop is given at Unix time ``now``: the people (radii grown by their age), or
    :data:`~conebot.safety.ssm.STALE` as the reason to brake when the data is stale."""
    if feed.stale(now):
        return People(stop=STALE)
    frame = feed.latest()
    if frame is None:
        return People()
    return People(
        frame.centers,
        frame.radii + grown_by_age(frame, params, now),
        np.asarray(frame.speeds, dtype=np.float64),
        frame.names,
    )
