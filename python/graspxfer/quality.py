"""Grasp quality (paper section IV.B, eq. 20): contacts by a line search along the closing axis,
the soft-finger grasp map's isotropy, the Ferrari-Canny L1 epsilon and an antipodal score.

>>> import graspxfer
>>> ev = graspxfer.quality.GraspEvaluator(cloud, normals)                        # doctest: +SKIP
>>> q = ev.evaluate(graspxfer.Grasp(T_object_grasp, width=0.08))                # doctest: +SKIP
>>> q.status, q.isotropy, q.epsilon, q.antipodal_score, q.contacts              # doctest: +SKIP
"""

from __future__ import annotations

from ._core.quality import *  # noqa: F403
from ._core.quality import __all__  # noqa: F401 (the binding's own list, set in C++)
