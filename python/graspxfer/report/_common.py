"""What the report modules share: argument checks, the picture types and one Agg canvas per figure.

matplotlib (the optional extra ``graspxfer[report]``) is imported by ``_figure`` only, when a
picture is drawn; without it the call raises graspxfer.MissingDependencyError naming the extra.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np

from .._poses import checked_pose

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

PathLike = Union[str, "os.PathLike[str]"]
Colour = Union[str, Sequence[float]]
#: (T_frame_grasp (4, 4), width m, label, score or matplotlib colour)
GraspDrawing = tuple[Any, float, str, Union[float, Colour]]

VIEWS: tuple[str, ...] = ("iso", "top", "front", "side")
DPI = 150  # px per inch of every picture unless a call says otherwise


# ----------------------------------------------------------------------------------------------
# Input checks (ValueError naming the argument, as everywhere in graspxfer)


def _points(name: str, a: Any, allow_empty: bool = False) -> np.ndarray:
    try:
        p = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected an (N, 3) array of float, got {type(a).__name__}") from e
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3), got {p.shape}")
    if not allow_empty and len(p) == 0:
        raise ValueError(f"{name}: expected at least one point, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: contains nan or inf")
    return p


def _pose(name: str, T: Any) -> np.ndarray:
    # Transferred grasps come out of an SVD, so anything not a rotation is a caller's mistake.
    return checked_pose(T, name, tol=1e-6)


def _length(name: str, v: Any, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise ValueError(f"{name}: expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f) or f < 0 or (positive and f == 0):
        need = "positive" if positive else "non-negative"
        raise ValueError(f"{name}: expected a finite {need} length in metres, got {v!r}")
    return f


def _png_path(path: PathLike) -> Path:
    p = Path(path)
    if p.suffix.lower() != ".png":
        raise ValueError(f"path: expected a file name ending in .png, got {str(path)!r}")
    return p


def _check_views(views: Sequence[str]) -> tuple[str, ...]:
    v = (views,) if isinstance(views, str) else tuple(views)
    if not v or any(x not in VIEWS for x in v) or len(set(v)) != len(v):
        raise ValueError(f"views: expected distinct names from {VIEWS}, got {views!r}")
    return v


def _check_dpi_figsize(dpi: Any, figsize: Any) -> None:
    if isinstance(dpi, bool) or not isinstance(dpi, numbers.Real) or not 10 <= dpi <= 1200:
        raise ValueError(f"dpi: expected a number in [10, 1200], got {dpi!r}")
    if figsize is not None:
        fs = np.asarray(figsize, dtype=float) if np.ndim(figsize) == 1 else None
        if fs is None or fs.shape != (2,) or not np.all(np.isfinite(fs)) or np.any(fs <= 0):
            raise ValueError(f"figsize: expected (width, height) in inches, got {figsize!r}")


def _transform(T: Optional[np.ndarray], p: np.ndarray) -> np.ndarray:
    return p if T is None else p @ T[:3, :3].T + T[:3, 3]


# ----------------------------------------------------------------------------------------------
# Figure plumbing: one Agg canvas per figure, no pyplot


def _matplotlib():
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as e:
        from .._deps import MissingDependencyError

        raise MissingDependencyError("graspxfer.report needs matplotlib: pip install 'graspxfer[report]'") from e
    return Figure, FigureCanvasAgg


def _figure(figsize: tuple[float, float], dpi: float) -> Figure:
    Figure, FigureCanvasAgg = _matplotlib()
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained", facecolor="white")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        # A fixed canvas (no bbox_inches="tight") so the file has exactly figsize * dpi pixels.
        fig.savefig(path, format="png", dpi=fig.dpi, facecolor="white")
    finally:
        fig.clear()
    return path
