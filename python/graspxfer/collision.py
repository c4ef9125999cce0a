"""Parallel-jaw gripper collision (FCL): the gripper as palm and finger boxes against an octree of
the object cloud and an optional table plane.

>>> import graspxfer
>>> from graspxfer import collision
>>> scene = collision.CollisionScene(cloud, graspxfer.GripperModel(),                  # doctest: +SKIP
...                                  collision.CollisionSceneOptions(table_plane=[0, 0, 1, 0]))
>>> r = scene.check(T_object_grasp, width=0.04, compute_distance=True)                # doctest: +SKIP
>>> r.collides, [(h.part, h.obstacle) for h in r.hits], r.min_distance                # doctest: +SKIP
"""

from __future__ import annotations

from ._core.collision import *  # noqa: F403
from ._core.collision import __all__  # noqa: F401 (the binding's own list, set in C++)
