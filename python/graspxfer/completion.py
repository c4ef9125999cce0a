"""Shape completion by the recognised template, visibility from the camera, and the local pose
refinement of transferred grasps.

>>> import graspxfer as gx
>>> res = gx.recognition.recognize(view_cloud, db)                             # doctest: +SKIP
>>> model = gx.completion.complete_object(view_cloud, db.templates[res.template_index], res.warp)  # doctest: +SKIP
>>> model.points[~model.observed]      # the predicted far side                 # doctest: +SKIP
>>> ev = gx.quality.GraspEvaluator(model.points, model.normals)                 # doctest: +SKIP
>>> gx.completion.refine_grasp_pose(ev, transferred_grasp).grasp.pose           # doctest: +SKIP
"""

from __future__ import annotations

from ._core.completion import *  # noqa: F403
from ._core.completion import __all__  # noqa: F401 (the binding's own list, set in C++)
