"""Grasp transfer through a warp (eq. 14-16): t' = T(t), R' = U V^T from svd(dT(t) R).

>>> moved = graspxfer.transfer.transfer_grasps(db[res.template_index].grasps, res.warp)  # doctest: +SKIP
>>> [(m.source_name, m.pose, m.grasp.width, m.distortion) for m in moved]                # doctest: +SKIP
"""

from __future__ import annotations

from ._core.transfer import *  # noqa: F403
from ._core.transfer import __all__  # noqa: F401 (the binding's own list, set in C++)
