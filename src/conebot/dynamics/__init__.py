"""Dynamics: inverse dynamics of the arm with its payload, and torque feasibility of plans.

:func:`inverse_dynamics` is a batched recursive Newton–Euler for the DH chain
(:mod:`conebot.dynamics.rnea`); :mod:`conebot.dynamics.feasibility` checks a plan's torques
against the motors over the growing payload and finds the uniform slow-down that makes a plan
torque-feasible.
"""

from conebot.dynamics.rnea import TorqueTerms, gravity_torque, inverse_dynamics, torque_terms

__all__ = ["TorqueTerms", "gravity_torque", "inverse_dynamics", "torque_terms"]
