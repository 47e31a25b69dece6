"""The arm itself: its data, DH tables, kinematics, singularities, symbolic form and shapes.

The lowest layer: nothing here imports another conebot subpackage.
"""
