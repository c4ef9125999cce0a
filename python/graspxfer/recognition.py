"""Recognition: coarse-to-fine alignment of every template onto an object, category by residual.

>>> from graspxfer import recognition
>>> res = recognition.recognize(cloud, db)                                    # doctest: +SKIP
>>> rec = recognition.Recognizer(db, opts)   # prepared once: many objects, many threads  # doctest: +SKIP
>>> rec.recognize(cloud).category, rec.recognize(cloud).aligned               # doctest: +SKIP
>>> res.category, res.dissimilarity, [s.dissimilarity for s in res.scores]    # doctest: +SKIP
>>> form = recognition.canonical_form(cloud)   # bending-invariant: geodesic distances by MDS  # doctest: +SKIP
>>> recognition.shape_distance(recognition.shape_signature(a), recognition.shape_signature(b))  # doctest: +SKIP
>>> recognition.calibrate_rigid_coverage(template, [scan_a, scan_b])   # the category's own floor  # doctest: +SKIP
>>> opts = recognition.RecognitionOptions(unknown_threshold=0.25, align=recognition.AlignOptions(yaw_steps=12))  # doctest: +SKIP
"""

from __future__ import annotations

from ._core.recognition import *  # noqa: F403
from ._core.recognition import __all__  # noqa: F401 (the binding's own list, set in C++)
