"""A physics twin: plans replayed in MuJoCo (:mod:`conebot.sim.replay`); needs ``conebot[sim]``."""

from conebot.sim.replay import CONTROLS, SimContact, SimResult, simulate

__all__ = ["CONTROLS", "SimContact", "SimResult", "simulate"]
