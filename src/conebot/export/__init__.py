"""Exports: the arm as URDF, the whole cell as MJCF, plans as ROS 2 trajectories and bags.

mujoco is needed only to load what is written here (the tests do); rosbags only for bags.
"""

from conebot.export.urdf import urdf, write_urdf

__all__ = ["urdf", "write_urdf"]
