"""Orientation search of eq. 21: turn each candidate about its grasp axis until IK reaches it
without collision, candidates best quality first; IK is any callable (e.g. robot.ik).

>>> import graspxfer
>>> res = graspxfer.orientation_search.search_orientations(grasps, qualities, T_base_object,  # doctest: +SKIP
...     ik=robot.ik, scene=graspxfer.collision.CollisionScene(cloud))
>>> res.ok, res.grasp.pose, res.joints, [c.reason for c in res.candidates]         # doctest: +SKIP
"""

from __future__ import annotations

from ._core.orientation_search import *  # noqa: F403
from ._core.orientation_search import __all__  # noqa: F401 (the binding's own list, set in C++)
