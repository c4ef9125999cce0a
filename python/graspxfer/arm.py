"""The whole arm: the robot's links against the cell and themselves, and the joint path of a pick.

The built-in FANUC LR Mate 200iD/7L carries ROS-Industrial's link collision meshes; any URDF's
``<collision>`` elements are read by ``Robot.from_urdf``. The planner checks the arm by itself
(``PlannerConfig.arm``); these classes run the same checks directly:

>>> import numpy as np, graspxfer as gx
>>> robot = gx.Robot.fanuc_lr_mate_200id_7l()
>>> model = gx.arm.ArmModel(robot)                      # FCL geometry of every link + the gripper
>>> box = gx.collision.KeepOutBox(center=np.array([0.45, 0.25, 0.3]), extents=np.array([0.1, 0.1, 0.6]))
>>> scene = gx.arm.ArmScene(model, table_plane=np.array([0, 0, 1, 0.0]), keep_out=[box])
>>> bool(scene.check(np.zeros(robot.dof)))              # the zero configuration is free
False
"""

from __future__ import annotations

from ._core.arm import *  # noqa: F403
from ._core.arm import __all__  # noqa: F401 (the binding's own list, set in C++)
