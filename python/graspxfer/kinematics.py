"""Robot kinematics: a serial chain from a URDF, forward kinematics and IK within joint limits.

>>> import numpy as np, graspxfer
>>> robot = graspxfer.Robot.fanuc_lr_mate_200id_7l()           # or Robot.from_urdf(path, base, tip)
>>> T = robot.fk(np.zeros(robot.dof))                           # (4, 4) T_base_tcp
>>> q = robot.ik(T, seed=np.zeros(robot.dof))                   # (dof,) within limits, or None
>>> res = robot.solve_ik(T, method="kdl_nr")                    # status, iterations, errors, time
>>> frames = robot.link_frames(np.zeros(robot.dof))             # T_base_link per robot.link_names
>>> len(robot.link_geometry)                                    # the links' collision meshes
7
"""

from __future__ import annotations

from pathlib import Path

from ._core import kinematics as _core_kinematics
from ._core.kinematics import *  # noqa: F403

_HERE = Path(__file__).resolve().parent
#: Folder of the URDFs shipped with graspxfer: the wheel's copy of the repository's data/robots,
#: or data/robots itself when the package runs from a source checkout (PYTHONPATH=python).
ROBOTS_DIR: Path = _HERE / "data" / "robots"
if not ROBOTS_DIR.is_dir() and (_HERE.parents[1] / "data" / "robots").is_dir():
    ROBOTS_DIR = _HERE.parents[1] / "data" / "robots"
#: The FANUC LR Mate 200iD/7L (base_link -> tool0); the same text is compiled into the C++ library.
FANUC_LR_MATE_200ID_7L_URDF: Path = ROBOTS_DIR / "fanuc_lrmate200id7l.urdf"

__all__ = _core_kinematics.__all__ + ["FANUC_LR_MATE_200ID_7L_URDF", "ROBOTS_DIR"]
