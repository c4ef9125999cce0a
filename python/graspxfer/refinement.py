"""Deprecated: the orientation search of eq. 21 is graspxfer.orientation_search (until 0.3).

The old names still work here, each with a DeprecationWarning naming its new one:
RefinementOptions -> OrientationSearchOptions, RefinementResult -> OrientationSearchResult,
RefinementStatus -> OrientationSearchStatus, refine_orientation -> search_orientations; the
other names (OrientationSample, CandidateReport, orientation_samples) are the same.
"""

from __future__ import annotations

import warnings as _warnings

from . import orientation_search as _new

_warnings.warn("graspxfer.refinement is deprecated: use graspxfer.orientation_search", DeprecationWarning, stacklevel=2)

_RENAMED = {
    "RefinementOptions": "OrientationSearchOptions",
    "RefinementResult": "OrientationSearchResult",
    "RefinementStatus": "OrientationSearchStatus",
    "refine_orientation": "search_orientations",
}

__all__: list[str] = []  # nothing new lives here


def __getattr__(name: str):
    new = _RENAMED.get(name, name)
    if new in _new.__all__:
        _warnings.warn(
            f"graspxfer.refinement.{name} is deprecated: use graspxfer.orientation_search.{new}",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(_new, new)
    raise AttributeError(f"module 'graspxfer.refinement' has no attribute {name!r}")
