"""Exports: the arm and the cell as URDF, the SRDF and a MoveIt 2 package (ROS 2), the whole
cell as MJCF, plans as ROS 2 trajectories and bags.

mujoco is needed only to load what is written here (the tests do); rosbags only for bags; ROS
for none of them.
"""

from conebot.export.urdf import urdf, write_urdf

__all__ = ["urdf", "write_urdf"]
