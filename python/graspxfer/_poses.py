"""The one check of a 4x4 rigid pose given from Python (the simulator, the report, the cell files
use it; each names its own argument and raises its own error type)."""

from __future__ import annotations

from typing import Any

import numpy as np

#: |R^T R - I| above this is not a rotation (poses from an SVD or a quaternion are far inside it)
ROTATION_TOL = 1e-5


def checked_pose(T: Any, name: str, *, error: type[Exception] = ValueError, tol: float = ROTATION_TOL) -> np.ndarray:
    """`T` as a float (4, 4) array, or `error` naming `name` and what is wrong: not a (4, 4) array
    of numbers, not all finite, a last row other than [0, 0, 0, 1], or a rotation block that is not
    a proper rotation (|R^T R - I| above `tol`, or a reflection)."""
    try:
        M = np.asarray(T, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name}: expected a (4, 4) pose, got {type(T).__name__}") from None
    if M.shape != (4, 4):
        raise error(f"{name}: expected a (4, 4) pose, got shape {M.shape}")
    if not np.isfinite(M).all():
        raise error(f"{name}: not all finite (NaN or inf)")
    if np.abs(M[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-9:
        raise error(f"{name}: the last row must be [0, 0, 0, 1], got {M[3].tolist()}")
    R = M[:3, :3]
    ortho = float(np.abs(R.T @ R - np.eye(3)).max())
    det = float(np.linalg.det(R))
    if ortho > tol or det < 0:
        raise error(
            f"{name}: the rotation part is not a rotation (|R^T R - I| = {ortho:.2e}, det = {det:.3f}); "
            "a pose is a rotation and a translation"
        )
    return M
