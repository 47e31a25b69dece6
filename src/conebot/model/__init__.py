"""The arm itself — its data, DH tables, kinematics, singularities, symbolic form and shapes —
and the cell it works in (:mod:`~conebot.model.cell`: stations, menu, geometry, SSM
parameters).

The lowest layer: nothing here imports another conebot subpackage.
"""
