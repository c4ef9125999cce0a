"""Templates (an example object of a category with taught grasps) and the template database.

A database is a folder: ``templates.json`` (versioned manifest: names, categories, grasp poses,
widths, tags) plus one cloud file per template. ``TemplateDatabase.load`` validates everything
and names the file and field at fault; ``save`` is atomic.

>>> g = graspxfer.Grasp("rim", pose=T_camera_grasp, width=0.03, tags=["task: handover"])  # doctest: +SKIP
>>> t = graspxfer.teach_template("cup", "mug_a", cloud_camera, [g])                      # doctest: +SKIP
>>> db = graspxfer.TemplateDatabase([t]); db.save("templates/")                           # doctest: +SKIP
"""

from __future__ import annotations

from ._core import Grasp
from ._core import templates as _core_templates
from ._core.templates import *  # noqa: F403

# Grasp is bound in the extension's root (planner and transfer use it too); exported here as before.
__all__ = _core_templates.__all__ + ["Grasp"]
