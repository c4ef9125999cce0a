"""Coherent Point Drift registration (rigid, affine, non-rigid); the source moves onto the target.

>>> import numpy as np, graspxfer
>>> res = graspxfer.cpd.nonrigid(source, target, beta=2.0, lam=50.0, w=0.1)   # doctest: +SKIP
>>> res.transform(grasp_centres), res.jacobian(grasp_centres)                  # doctest: +SKIP
"""

from __future__ import annotations

from ._core import AffineWarp, ComposedWarp, NonrigidWarp, RigidWarp, Warp, compose
from ._core import cpd as _core_cpd
from ._core.cpd import *  # noqa: F403

# The warps a registration returns (Result.warp()) are bound in the extension's root because
# recognition, transfer and completion take them too; this module is their public home.
__all__ = _core_cpd.__all__ + ["AffineWarp", "ComposedWarp", "NonrigidWarp", "RigidWarp", "Warp", "compose"]
