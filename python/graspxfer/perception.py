"""From a depth-camera scene to one clean cloud per object.

crop to the workspace -> remove the empty-workspace snapshot (or the table plane) -> voxel grid ->
statistical outlier removal -> clustering -> cluster size limits -> normals. Clustering is LCCP on
supervoxels by default (ClusterMethod.Lccp: Stein et al. 2014; colour-aware when `colors` are given;
smooth seams and the insides of containers joined again), which separates touching and stacked
objects; ClusterMethod.Dbscan is the paper's DBSCAN with a concave-crease cut. Every step is also a function of its own; each returns rows of its input so results map
back to pixels.

>>> import graspxfer
>>> scene = graspxfer.io.read_cloud_data("scene.pcd", keep_invalid=True)           # doctest: +SKIP
>>> result = graspxfer.perception.segment(scene.points, graspxfer.perception.SegmentationConfig())  # doctest: +SKIP
>>> [(o.cloud.shape, o.box.extents) for o in result.objects]                        # doctest: +SKIP
"""

from __future__ import annotations

from ._core.perception import *  # noqa: F403
from ._core.perception import __all__  # noqa: F401 (the binding's own list, set in C++)
