"""Report pictures and pages: grippers on objects, confusion matrices, stage timings, scenes.

Pure functions over numpy arrays and plain Python values, independent of the planner's types, so
``graspxfer demo``, ``graspxfer plan --picture`` and user scripts share them. matplotlib (the
optional extra ``graspxfer[report]``) is imported inside the plotting functions, so
``import graspxfer`` stays fast and works without it. Every figure is drawn on its own Agg canvas
without pyplot, so there is no global figure registry, no window and nothing shared between calls
or threads; each figure is cleared once its PNG is written.

>>> from graspxfer import report                                               # doctest: +SKIP
>>> report.plot_object_grasps("out/cup.png", cloud, [(T, 0.04, "handle", 0.8)])  # doctest: +SKIP
>>> report.write_report("out", "Demo", [report.Section("Cup", images=["cup.png"])])
...                                                                            # doctest: +SKIP
"""
from __future__ import annotations

import html
import math
import numbers
import os
import re
import urllib.parse
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence, Union

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

PathLike = Union[str, "os.PathLike[str]"]
Colour = Union[str, Sequence[float]]
#: (T_frame_grasp (4, 4), width m, label, score or matplotlib colour)
GraspDrawing = tuple[Any, float, str, Union[float, Colour]]

VIEWS: tuple[str, ...] = ("iso", "top", "front", "side")
DPI = 150  # px per inch of every picture unless a call says otherwise

__all__ = [
    "DPI",
    "VIEWS",
    "Section",
    "confusion_annotations",
    "format_cell",
    "gripper_wireframe",
    "markdown_table",
    "plot_confusion",
    "plot_object_grasps",
    "plot_scene",
    "plot_timings",
    "row_percentages",
    "write_report",
]

_VIEW_TITLES = {"iso": "iso view", "top": "top view (down -z)", "front": "front view (along +y)",
                "side": "side view (along -x)"}
_PLANE_AXES = {"top": (0, 1), "front": (0, 2), "side": (1, 2)}  # data axes on screen x, y
_DEPTH_AXIS = {"top": 2, "front": 1, "side": 0}  # larger value = nearer the viewer
_DEPTH_SIGN = {"top": 1.0, "front": -1.0, "side": 1.0}
_HIGHLIGHT = "#d62728"  # the chosen grasp in scene pictures
_NO_SCORE = "#8c8c8c"  # a grasp whose score is nan


# ----------------------------------------------------------------------------------------------
# Input checks (ValueError naming the argument, as everywhere in graspxfer)


def _points(name: str, a: Any, allow_empty: bool = False) -> np.ndarray:
    try:
        p = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected an (N, 3) array of float, got {type(a).__name__}") \
            from e
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name}: expected shape (N, 3), got {p.shape}")
    if not allow_empty and len(p) == 0:
        raise ValueError(f"{name}: expected at least one point, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: contains nan or inf")
    return p


def _pose(name: str, T: Any) -> np.ndarray:
    try:
        M = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: expected a (4, 4) pose, got {type(T).__name__}") from e
    if M.shape != (4, 4):
        raise ValueError(f"{name}: expected shape (4, 4), got {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name}: contains nan or inf")
    R = M[:3, :3]
    # Transferred grasps come out of an SVD, so anything not a rotation is a caller's mistake.
    if np.abs(R @ R.T - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise ValueError(f"{name}: rotation part is not a proper rotation")
    if np.abs(M[3] - [0, 0, 0, 1]).max() > 1e-9:
        raise ValueError(f"{name}: last row must be [0, 0, 0, 1], got {M[3].tolist()}")
    return M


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
# Geometry


def gripper_wireframe(T_frame_grasp: Any, width: float, finger_length: float = 0.05,
                      finger_depth: float = 0.02, palm_depth: float = 0.03) -> list[np.ndarray]:
    """A parallel-jaw gripper as six (2, 3) line segments in the frame of T_frame_grasp.

    In the gripper frame (origin midway between the pads, y = closing axis, z = approach from the
    palm towards the object, x = y cross z) the pad centres are at y = -width/2 and +width/2 on the
    origin plane. Each finger runs along z from its tip, ``finger_depth`` beyond the pads towards
    the object, back to the palm, ``finger_length`` from the tip; the stem continues ``palm_depth``
    behind the palm. Segments, in order: finger at -y, finger at +y, palm (joining the finger
    bases), stem (from the palm's middle along -z), pad at -y, pad at +y (each pad a tick along x,
    ``finger_depth`` long, centred on the pad centre). Each segment is [start, end] in metres.
    """
    T = _pose("T_frame_grasp", T_frame_grasp)
    w = _length("width", width)
    fl = _length("finger_length", finger_length, positive=True)
    fd = _length("finger_depth", finger_depth)
    pd = _length("palm_depth", palm_depth)
    if fd >= fl:
        raise ValueError(f"finger_depth: must be shorter than finger_length ({fl}) so the palm "
                         f"lies behind the pads, got {finger_depth!r}")
    h, tip, palm = 0.5 * w, fd, fd - fl
    local = np.array([
        [[0, -h, tip], [0, -h, palm]],
        [[0, h, tip], [0, h, palm]],
        [[0, -h, palm], [0, h, palm]],
        [[0, 0, palm], [0, 0, palm - pd]],
        [[-fd / 2, -h, 0], [fd / 2, -h, 0]],
        [[-fd / 2, h, 0], [fd / 2, h, 0]],
    ], dtype=float)
    world = local @ T[:3, :3].T + T[:3, 3]
    return [seg.copy() for seg in world]


# ----------------------------------------------------------------------------------------------
# Figure plumbing: one Agg canvas per figure, no pyplot


def _matplotlib():
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as e:  # pragma: no cover - exercised only without matplotlib
        raise ImportError("graspxfer.report needs matplotlib: pip install 'graspxfer[report]'") \
            from e
    return Figure, FigureCanvasAgg


def _figure(figsize: tuple[float, float], dpi: float) -> "Figure":
    Figure, FigureCanvasAgg = _matplotlib()
    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained", facecolor="white")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: "Figure", path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        # A fixed canvas (no bbox_inches="tight") so the file has exactly figsize * dpi pixels.
        fig.savefig(path, format="png", dpi=fig.dpi, facecolor="white")
    finally:
        fig.clear()
    return path


def _subsample(p: np.ndarray, max_points: int, name: str = "max_points") -> np.ndarray:
    if isinstance(max_points, bool) or not isinstance(max_points, numbers.Integral) \
            or max_points < 1:
        raise ValueError(f"{name}: expected a positive integer, got {max_points!r}")
    if len(p) <= max_points:
        return p
    # Evenly spaced indices keep the picture deterministic and spread over the cloud.
    return p[np.linspace(0, len(p) - 1, int(max_points)).round().astype(np.int64)]


def _bounds(points: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Centre and per-axis half spans of a box around points, the same scale on every axis.

    Thin axes are widened to 0.45 of the longest: flat objects keep a readable height, and
    mplot3d places a flatter box's z label outside the axes.
    """
    lo, hi = points.min(axis=0), points.max(axis=0)
    span = np.maximum(hi - lo, 0.45 * float((hi - lo).max()))
    half = np.maximum(0.5 * span * (1 + 2 * margin), 1e-3)
    return 0.5 * (lo + hi), half


def _style_3d(ax: Any, centre: np.ndarray, half: np.ndarray) -> None:
    from matplotlib.ticker import MaxNLocator

    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
        axis.set_pane_color((0.965, 0.965, 0.965, 1.0))
        axis._axinfo["grid"].update(color=(0.85, 0.85, 0.85, 1.0), linewidth=0.6)
    ax.set_xlim(centre[0] - half[0], centre[0] + half[0])
    ax.set_ylim(centre[1] - half[1], centre[1] + half[1])
    ax.set_zlim(centre[2] - half[2], centre[2] + half[2])
    # Box sides proportional to the data spans: one metre is equally long along x, y and z.
    ax.set_box_aspect(tuple(half / half.max()), zoom=0.92)
    ax.tick_params(labelsize=7, pad=1)
    ax.set_xlabel("x [m]", fontsize=8, labelpad=2)
    ax.set_ylabel("y [m]", fontsize=8, labelpad=2)
    ax.set_zlabel("z [m]", fontsize=8, labelpad=0)


def _style_2d(ax: Any, view: str, centre: np.ndarray, half: np.ndarray) -> None:
    from matplotlib.ticker import MaxNLocator

    i, j = _PLANE_AXES[view]
    ax.set_xlim(centre[i] - half[i], centre[i] + half[i])
    ax.set_ylim(centre[j] - half[j], centre[j] + half[j])
    ax.set_aspect("equal", adjustable="box")
    # Fewer ticks on the narrower side so its labels never run into each other.
    nx, ny = (4, 5) if half[i] < half[j] else (5, 4) if half[j] < half[i] else (5, 5)
    ax.xaxis.set_major_locator(MaxNLocator(nx))
    ax.yaxis.set_major_locator(MaxNLocator(ny))
    ax.tick_params(labelsize=7)
    ax.set_xlabel(f"{'xyz'[i]} [m]", fontsize=8)
    ax.set_ylabel(f"{'xyz'[j]} [m]", fontsize=8)
    ax.grid(True, color="0.9", linewidth=0.6)
    ax.set_axisbelow(True)
    for s in ax.spines.values():
        s.set_color("0.7")


def _add_views(fig: "Figure", views: Sequence[str]) -> list[Any]:
    if "iso" in views and len(views) > 1:
        # Constrained layout does not see a 3-D axes' tick labels, so leave room for them.
        fig.get_layout_engine().set(wspace=0.08)
    return [_add_view(fig, len(views), k, v) for k, v in enumerate(views)]


def _add_view(fig: "Figure", n: int, k: int, view: str) -> Any:
    if view == "iso":
        ax = fig.add_subplot(1, n, k + 1, projection="3d")
        ax.view_init(elev=28, azim=-58)
        # Draw by z-order, not by mplot3d's depth sort, so grippers stay visible over the cloud.
        ax.computed_zorder = False
    else:
        ax = fig.add_subplot(1, n, k + 1)
    ax.set_title(_VIEW_TITLES[view], fontsize=9, color="0.3")
    return ax


def _height_colours(p: np.ndarray) -> np.ndarray:
    import matplotlib

    z = p[:, 2]
    span = float(z.max() - z.min())
    t = (z - z.min()) / span if span > 0 else np.full(len(z), 0.5)
    # A muted slice of a sequential map: the cloud stays readable but recedes behind the grippers.
    return matplotlib.colormaps["bone"](0.35 + 0.45 * t)


def _draw_points(ax: Any, view: str, p: np.ndarray, colours: Any, size: float,
                 zorder: float = 1.0, label: Optional[str] = None) -> None:
    """colours: one matplotlib colour, or an (N, 4) RGBA array with one row per point."""
    if len(p) == 0:
        return
    per_point = isinstance(colours, np.ndarray) and colours.ndim == 2
    if view == "iso":
        kw = dict(c=colours) if per_point else dict(color=colours)
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=size, linewidths=0, depthshade=False,
                   zorder=zorder, label=label, **kw)
        return
    i, j = _PLANE_AXES[view]
    # Painter's order: points nearer the viewer are drawn last.
    order = np.argsort(_DEPTH_SIGN[view] * p[:, _DEPTH_AXIS[view]], kind="stable")
    kw = dict(c=colours[order]) if per_point else dict(color=colours)
    ax.scatter(p[order, i], p[order, j], s=size, linewidths=0, zorder=zorder, label=label, **kw)


def _draw_segments(ax: Any, view: str, segments: list[np.ndarray], colour: Any, width: float,
                   outline: bool, zorder: float) -> None:
    from mpl_toolkits.mplot3d.art3d import Line3DCollection
    from matplotlib.collections import LineCollection

    segs = np.asarray(segments)
    layers = [("black", width + 2.2, zorder)] if outline else []
    layers.append((colour, width, zorder + 0.1))
    for c, lw, z in layers:
        if view == "iso":
            coll = Line3DCollection(segs, colors=[c], linewidths=lw, capstyle="round")
            coll.set_zorder(z + 2)
            ax.add_collection3d(coll)
        else:
            i, j = _PLANE_AXES[view]
            ax.add_collection(LineCollection(segs[:, :, [i, j]], colors=[c], linewidths=lw,
                                             capstyle="round", zorder=z + 2))


def _declutter(fig: "Figure", placements: list[tuple[Any, list[Any]]]) -> None:
    """Moves 2-D labels up or down, in steps of their height, until no two overlap.

    placements: (axes, its texts in priority order). Layout runs first so the shifts are in
    final pixels; labels are clipped artists, which constrained layout ignores, so moving them
    would not change it. Call it last, when everything else is on the figure.
    """
    if not any(texts for _, texts in placements):
        return
    fig.get_layout_engine().execute(fig)
    # The layout is final now; saving without the engine skips a second, identical pass.
    fig.set_layout_engine("none")
    renderer = fig.canvas.get_renderer()
    for ax, texts in placements:
        taken: list[Any] = []
        for t in texts:
            # The rounded box around the text adds 0.2 em of padding on each side.
            box = t.get_window_extent(renderer).expanded(1.12, 1.6)
            shift = 0.0
            for k in range(1, 16):
                if not any(box.translated(0, shift).overlaps(b) for b in taken):
                    break
                shift = box.height * ((k + 1) // 2) * (1 if k % 2 else -1)
            box = box.translated(0, shift)
            taken.append(box)
            if shift:
                x, y = ax.transData.transform(t.get_position())
                t.set_position(ax.transData.inverted().transform((x, y + shift)))


def _draw_text(ax: Any, view: str, at: np.ndarray, text: str, bold: bool = False,
               edge: Any = "0.6", size: float = 7.0) -> Any:
    box = dict(boxstyle="round,pad=0.2", facecolor="white", alpha=0.85, edgecolor=edge,
               linewidth=0.6)
    kw = dict(fontsize=size, fontweight="bold" if bold else "normal", ha="center",
              va="center", bbox=box, zorder=50)
    if view == "iso":
        return ax.text(at[0], at[1], at[2], text, **kw)
    i, j = _PLANE_AXES[view]
    return ax.text(at[i], at[j], text, clip_on=True, **kw)


# ----------------------------------------------------------------------------------------------
# Objects with their grasps


def _is_score(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def plot_object_grasps(path: PathLike, cloud: Any, grasps: Sequence[GraspDrawing],
                       title: Optional[str] = None, highlight: Optional[int] = None,
                       views: Sequence[str] = ("iso", "top"), *,
                       score_label: str = "grasp quality",
                       score_range: Optional[tuple[float, float]] = None,
                       T_plot_data: Any = None, show_labels: bool = True,
                       max_points: int = 20000, dpi: float = DPI,
                       figsize: Optional[tuple[float, float]] = None) -> Path:
    """An object cloud with each grasp drawn as a gripper wireframe, one subplot per view; a PNG.

    Parameters
    ----------
    path : where the PNG goes (must end in .png; missing folders are created).
    cloud : (N, 3) object points in metres, N >= 1; coloured by height (z of the plot frame).
    grasps : (T_frame_grasp (4, 4), width m, label, score or colour) per grasp, T in the cloud's
        frame. A number is a score, mapped through viridis with a colour bar (nan draws grey); a
        matplotlib colour (name, hex or RGB tuple) is used as it is. Empty labels draw no text.
    title : figure title; the highlighted grasp's label and score are added below it.
    highlight : index into grasps of the chosen grasp, drawn thicker with a black outline.
    views : subplots, any of "iso", "top", "front", "side"; every view has equal axis scales.
    score_range : (vmin, vmax) of the colour bar; default the scores' range.
    T_plot_data : optional (4, 4) pose applied to the cloud and grasps before plotting, e.g. to
        show a camera-frame cloud with the table's z up.
    max_points : the cloud is subsampled evenly to at most this many points for drawing.
    dpi, figsize : picture size; default figsize is 4 x 4 inches per view (+1.1 for the colour
        bar), i.e. 1365 x 600 px for two views with scores, 1200 x 600 without.

    Returns the path of the PNG.
    """
    out = _png_path(path)
    pts = _points("cloud", cloud)
    vs = _check_views(views)
    _check_dpi_figsize(dpi, figsize)
    Tp = None if T_plot_data is None else _pose("T_plot_data", T_plot_data)
    if isinstance(grasps, (str, bytes)) or not isinstance(grasps, Sequence):
        raise ValueError(f"grasps: expected a list of (T, width, label, score), got "
                         f"{type(grasps).__name__}")
    if highlight is not None and (isinstance(highlight, bool)
                                  or not isinstance(highlight, numbers.Integral)
                                  or not 0 <= highlight < len(grasps)):
        raise ValueError(f"highlight: expected None or an index in [0, {len(grasps)}), "
                         f"got {highlight!r}")
    import matplotlib
    from matplotlib.colors import Normalize, to_rgba

    frames, widths, labels, values = [], [], [], []
    for k, g in enumerate(grasps):
        if not isinstance(g, Sequence) or isinstance(g, (str, bytes)) or len(g) != 4:
            raise ValueError(f"grasps[{k}]: expected (T, width, label, score or colour), got "
                             f"{g!r:.80}")
        T, w, lab, val = g
        frames.append(_pose(f"grasps[{k}] T", T))
        widths.append(_length(f"grasps[{k}] width", w))
        labels.append(str(lab))
        if not _is_score(val):
            try:
                val = to_rgba(val)
            except (TypeError, ValueError) as e:
                raise ValueError(f"grasps[{k}]: expected a score or a matplotlib colour, got "
                                 f"{val!r}") from e
        values.append(val)
    scores = np.array([float(v) for v in values if _is_score(v)])
    finite = scores[np.isfinite(scores)]
    norm = None
    if len(finite):
        if score_range is not None:
            lo, hi = (float(x) for x in score_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"score_range: expected (vmin, vmax) with vmin < vmax, got "
                                 f"{score_range!r}")
        else:
            lo, hi = float(finite.min()), float(finite.max())
            if hi - lo < 1e-12:
                lo, hi = lo - 0.5, hi + 0.5
        norm = Normalize(lo, hi)
    cmap = matplotlib.colormaps["viridis"]
    colours = [(_NO_SCORE if not math.isfinite(float(v)) else cmap(norm(float(v))))
               if _is_score(v) else v for v in values]

    pts = _transform(Tp, pts)
    frames = [f if Tp is None else Tp @ f for f in frames]
    wires = [gripper_wireframe(f, w) for f, w in zip(frames, widths)]
    shown = _subsample(pts, max_points)
    extent = np.vstack([pts] + [np.vstack(w) for w in wires]) if wires else pts
    centre, half = _bounds(extent, margin=0.1)

    n = len(vs)
    if figsize is None:
        figsize = (4.0 * n + (1.1 if norm is not None else 0.0), 4.0)
    fig = _figure(tuple(figsize), dpi)
    order = [k for k in range(len(wires)) if k != highlight] + \
        ([highlight] if highlight is not None else [])
    axes = _add_views(fig, vs)
    placements = []
    for ax, view in zip(axes, vs):
        _draw_points(ax, view, shown, _height_colours(shown), 2.0 if view == "iso" else 2.5)
        texts = []
        for k in order:
            chosen = k == highlight
            _draw_segments(ax, view, wires[k], colours[k], 3.0 if chosen else 1.4, chosen,
                           10.0 if chosen else 5.0)
            # Labels overlap in the iso view, so it names only the chosen grasp.
            if show_labels and labels[k] and (chosen or view != "iso"):
                # The stem's far end lies away from the object, where the text stays readable.
                texts.append(_draw_text(ax, view, wires[k][3][1], labels[k], bold=chosen))
        if view != "iso":
            # The chosen grasp (drawn last) keeps its place; the others make way.
            placements.append((ax, texts[::-1]))
        if view == "iso":
            _style_3d(ax, centre, half)
        else:
            _style_2d(ax, view, centre, half)
    if norm is not None:
        from matplotlib.cm import ScalarMappable

        cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=axes, shrink=0.75,
                          aspect=25, pad=0.02)
        cb.set_label(score_label, fontsize=8)
        cb.ax.tick_params(labelsize=7)
    heading = title or ""
    if highlight is not None:
        v = values[highlight]
        what = f"chosen: {labels[highlight] or f'grasp {highlight}'}"
        if _is_score(v):
            what += f" ({score_label} {float(v):.3f})"
        heading = f"{heading}\n{what}" if heading else what
    if heading:
        fig.suptitle(heading, fontsize=10)
    _declutter(fig, placements)
    return _save(fig, out)


# ----------------------------------------------------------------------------------------------
# Scenes


def plot_scene(path: PathLike, scene_cloud: Any, clusters: Sequence[Any], labels: Sequence[str],
               chosen: Optional[tuple[Any, float]] = None, *, title: Optional[str] = None,
               views: Sequence[str] = ("iso", "top"), T_plot_data: Any = None,
               max_points: int = 30000, dpi: float = DPI,
               figsize: Optional[tuple[float, float]] = None) -> Path:
    """A segmented scene: the whole cloud in grey, each cluster in its colour, labels at the
    cluster centroids, and the chosen grasp as a red gripper; one subplot per view; a PNG.

    Parameters
    ----------
    path : where the PNG goes (must end in .png).
    scene_cloud : (M, 3) scene points (table included), metres; may be empty if clusters are not.
    clusters : (N_i, 3) points per segmented object, N_i >= 1, same frame as scene_cloud.
    labels : one text per cluster (e.g. "cup 0.004"), drawn above the cluster's centroid.
    chosen : (T_frame_grasp (4, 4), width m) of the grasp to execute, or None.
    views, T_plot_data, max_points, dpi, figsize : as in plot_object_grasps (default 4 x 4 inches
        per view: 1200 x 600 px for two views).

    Returns the path of the PNG.
    """
    out = _png_path(path)
    scene = _points("scene_cloud", scene_cloud, allow_empty=True)
    vs = _check_views(views)
    _check_dpi_figsize(dpi, figsize)
    Tp = None if T_plot_data is None else _pose("T_plot_data", T_plot_data)
    if isinstance(clusters, np.ndarray) or not isinstance(clusters, Sequence):
        raise ValueError(f"clusters: expected a list of (N_i, 3) arrays, got "
                         f"{type(clusters).__name__}")
    objs = [_points(f"clusters[{i}]", c) for i, c in enumerate(clusters)]
    if isinstance(labels, str) or not isinstance(labels, Sequence) or len(labels) != len(objs):
        raise ValueError(f"labels: expected one label per cluster ({len(objs)}), got "
                         f"{labels!r:.80}")
    wire = None
    if chosen is not None:
        if not isinstance(chosen, Sequence) or len(chosen) != 2:
            raise ValueError(f"chosen: expected None or (T, width), got {chosen!r:.80}")
        Tc = _pose("chosen T", chosen[0])
        wire = gripper_wireframe(Tc if Tp is None else Tp @ Tc, _length("chosen width", chosen[1]))
    if len(scene) == 0 and not objs:
        raise ValueError("scene_cloud: empty, and there are no clusters to show")
    import matplotlib
    from matplotlib.lines import Line2D

    scene = _transform(Tp, scene)
    objs = [_transform(Tp, c) for c in objs]
    extent = np.vstack([scene] + objs + ([np.vstack(wire)] if wire else []))
    centre, half = _bounds(extent, margin=0.03)
    # tab10 without its red, which marks the chosen grasp.
    palette = [c for k, c in enumerate(matplotlib.colormaps["tab10"].colors) if k != 3]
    colours = [palette[i % len(palette)] for i in range(len(objs))]
    # Clusters get their own budget so a large table never thins the objects.
    shown_scene = _subsample(scene, max_points)
    shown_objs = [_subsample(c, max(1, max_points // max(1, len(objs)))) for c in objs]

    n = len(vs)
    fig = _figure(tuple(figsize) if figsize is not None else (4.0 * n, 4.0), dpi)
    placements = []
    for vi, (ax, view) in enumerate(zip(_add_views(fig, vs), vs)):
        _draw_points(ax, view, shown_scene, "#c8c8c8", 1.0 if view == "iso" else 1.5, 0.5)
        for c, col in zip(shown_objs, colours):
            _draw_points(ax, view, c, col, 2.0 if view == "iso" else 3.0, 1.0)
        if wire is not None:
            _draw_segments(ax, view, wire, _HIGHLIGHT, 2.6, True, 10.0)
        texts = []
        for c, col, lab in zip(objs, colours, labels):
            # The iso view names the clusters (first line); the 2-D views carry the full labels,
            # moved apart where they would overlap.
            if str(lab):
                # Above the cluster as the view shows it, so the label does not hide it.
                top = c.mean(axis=0)
                top[2] = c[:, 2].max() + 0.04 * float(half.max())
                if view == "top":
                    top[1] = c[:, 1].max() + 0.08 * float(half.max())
                elif view == "side":
                    top[2] = c[:, 2].max() + 0.08 * float(half.max())
                text = str(lab) if view != "iso" or len(objs) == 1 else str(lab).split("\n", 1)[0]
                texts.append(_draw_text(ax, view, top, text, edge=col, size=7.0 if view != "iso" else 6.5))
        if view != "iso":
            placements.append((ax, texts))
        if view == "iso":
            _style_3d(ax, centre, half)
        else:
            _style_2d(ax, view, centre, half)
        if vi == n - 1:
            handles = [Line2D([], [], ls="", marker="o", ms=4, color="#c8c8c8",
                              label="scene (not clustered)")] if len(scene) else []
            if wire is not None:
                handles.append(Line2D([], [], color=_HIGHLIGHT, lw=2.6, label="chosen grasp"))
            if handles:
                ax.legend(handles=handles, fontsize=7, loc="lower right", framealpha=0.9)
    fig.suptitle(title or f"Scene: {len(objs)} cluster{'s' if len(objs) != 1 else ''}",
                 fontsize=10)
    _declutter(fig, placements)
    return _save(fig, out)


# ----------------------------------------------------------------------------------------------
# Plans: what was seen, what it was taken for, and why it failed


@dataclass
class PlanPicture:
    """What the picture of a plan shows (plot_plan draws exactly this).

    clusters : (N_i, 3) points per object, in the plot frame.
    labels : per cluster: its number, recognised category (or "unknown (nearest X)") and, when
        it got no executable grasp, the plan's status and reason.
    chosen : (T_plot_grasp, width) of the grasp to execute, or None when none was chosen.
    scene : (M, 3) scene points in the plot frame (empty for an object plan).
    T_plot_camera : the pose applied to the camera-frame data (the robot base frame by default).
    title : the figure title (the plan's status and message).
    """

    clusters: list
    labels: list
    chosen: Optional[tuple]
    scene: np.ndarray
    T_plot_camera: np.ndarray
    title: str


def _wrap(text: str, width: int = 44, lines: int = 2) -> str:
    import textwrap

    parts = textwrap.wrap(str(text), width)
    if len(parts) > lines:
        parts = parts[:lines]
        parts[-1] = parts[-1][:max(0, width - 3)] + "..."
    return "\n".join(parts)


def _object_label(k: Optional[int], plan: Any) -> str:
    head = f"{k}: " if k is not None else ""
    rec = plan.recognition
    if plan.category and plan.category != "unknown":
        what = plan.category
    elif getattr(rec, "nearest_category", ""):
        what = f"unknown (nearest {rec.nearest_category})"
    else:
        what = plan.category or "not recognised"
    label = f"{head}{what}"
    if not plan.ok():
        label += "\n" + _wrap(f"{plan.status}: {plan.message}")
    else:
        label += f"\nok: {plan.grasp.name}"
    return label


def plan_picture(plan: Any, scene_cloud: Any = None, object_cloud: Any = None,
                 T_plot_camera: Any = None) -> PlanPicture:
    """The data of plot_plan for a ScenePlan (every segmented cluster, labelled with its
    recognised category and why it failed) or a GraspPlan (the object cloud, labelled likewise).

    scene_cloud : the scene the ScenePlan came from (drawn grey behind the clusters), camera frame.
    object_cloud : the cloud a GraspPlan was planned on, camera frame (needed for a GraspPlan).
    T_plot_camera : frame to draw in; default identity (pass T_base_camera for z up).
    A grasp is drawn only when the plan chose one.
    """
    T = np.eye(4) if T_plot_camera is None else _pose("T_plot_camera", T_plot_camera)
    clusters, labels, chosen = [], [], None
    if hasattr(plan, "segmentation"):  # ScenePlan
        segs = list(plan.segmentation.objects)
        plans = list(plan.objects)
        for k, seg in enumerate(segs):
            clusters.append(_transform(T, np.asarray(seg.cloud)))
            if k < len(plans):
                labels.append(_object_label(k, plans[k]))
            else:
                labels.append(f"{k}: not planned")
        if plan.ok():
            c = plan.chosen()
            chosen = (T @ np.asarray(c.T_camera_grasp), float(c.grasp.width))
        scene = np.zeros((0, 3))
        if scene_cloud is not None:
            raw = np.asarray(scene_cloud, dtype=float)
            if raw.ndim == 2 and raw.shape[1] == 3:
                raw = raw[np.isfinite(raw).all(axis=1)]  # organised clouds: NaN rows are pixels without depth
            scene = _transform(T, _points("scene_cloud", raw, allow_empty=True))
        n = len(segs)
        title = f"{plan.status}: {_wrap(plan.message, 90, 2)}\n{n} cluster{'s' if n != 1 else ''}"
        if plan.ok():
            title += f"; chosen: object {plan.chosen_object} ({plan.chosen().category})"
    else:  # GraspPlan of one object
        if object_cloud is None:
            raise ValueError("object_cloud: needed to draw a GraspPlan (the cloud it was planned on)")
        clusters.append(_transform(T, _points("object_cloud", object_cloud)))
        labels.append(_object_label(None, plan))
        if plan.ok():
            chosen = (T @ np.asarray(plan.T_camera_grasp), float(plan.grasp.width))
        scene = np.zeros((0, 3))
        title = f"{plan.status}: {_wrap(plan.message, 90, 2)}"
    return PlanPicture(clusters, labels, chosen, scene, T, title)


def plot_plan(path: PathLike, plan: Any, scene_cloud: Any = None, object_cloud: Any = None,
              T_plot_camera: Any = None, **kwargs: Any) -> Path:
    """A PNG of a plan (plan_picture): every cluster with its category and failure reason, the
    chosen grasp only when there is one. kwargs go to plot_scene (views, dpi, figsize...)."""
    pic = plan_picture(plan, scene_cloud, object_cloud, T_plot_camera)
    if not pic.clusters and len(pic.scene) == 0:
        raise ValueError("plan: nothing to draw (no scene cloud and no clusters)")
    scene = pic.scene
    if pic.clusters and len(scene):
        # The picture is about the objects: the scene around them, not the whole room.
        allc = np.vstack(pic.clusters)
        lo, hi = allc.min(axis=0), allc.max(axis=0)
        margin = 0.5 * float((hi - lo).max()) + 0.05
        keep = ((scene >= lo - margin) & (scene <= hi + margin)).all(axis=1)
        scene = scene[keep]
    return plot_scene(path, scene, pic.clusters, pic.labels, pic.chosen, title=pic.title, **kwargs)


# ----------------------------------------------------------------------------------------------
# Confusion matrix


def _counts(matrix: Any) -> np.ndarray:
    try:
        m = np.asarray(matrix, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"matrix: expected a 2-D array of counts, got {type(matrix).__name__}") \
            from e
    if m.ndim != 2 or m.shape[0] == 0:
        raise ValueError(f"matrix: expected shape (K, K) or (K, K + 1) with K >= 1, got {m.shape}")
    if m.shape[1] not in (m.shape[0], m.shape[0] + 1):
        raise ValueError(f"matrix: expected K or K + 1 (unknown) columns for K = {m.shape[0]} "
                         f"rows, got shape {m.shape}")
    if not np.all(np.isfinite(m)) or np.any(m < 0) or np.any(m != np.round(m)):
        raise ValueError("matrix: expected non-negative whole counts")
    return m.astype(np.int64)


def row_percentages(matrix: Any, decimals: int = 1) -> np.ndarray:
    """Row-normalised percentages rounded to `decimals` places so that every non-empty row sums
    to exactly 100 (largest-remainder rounding); empty rows are all zero. Shape of matrix."""
    m = _counts(matrix)
    if isinstance(decimals, bool) or not isinstance(decimals, numbers.Integral) \
            or not 0 <= decimals <= 6:
        raise ValueError(f"decimals: expected an integer in [0, 6], got {decimals!r}")
    units = 100 * 10 ** int(decimals)  # a row's total in the smallest displayed step
    out = np.zeros(m.shape, dtype=np.int64)
    for r, row in enumerate(m):
        total = int(row.sum())
        if total == 0:
            continue
        num = row * units
        base = num // total
        # Integer arithmetic: the remainders are exact, so ties break the same way every time.
        rest = num - base * total
        missing = units - int(base.sum())
        take = np.argsort(-rest, kind="stable")[:missing]
        base[take] += 1
        out[r] = base
    return out / 10 ** int(decimals)


def confusion_annotations(matrix: Any, decimals: int = 1) -> list[list[str]]:
    """The text drawn in each cell of plot_confusion: "count\\npercent%" for non-zero cells
    (percent of the row, see row_percentages) and "0" for empty cells."""
    m = _counts(matrix)
    pct = row_percentages(m, decimals)
    return [[f"{c}\n{p:.{decimals}f}%" if c else "0" for c, p in zip(row, prow)]
            for row, prow in zip(m.tolist(), pct)]


def plot_confusion(path: PathLike, matrix: Any, labels: Sequence[str],
                   title: str = "Classification", *, unknown_label: str = "unknown",
                   dpi: float = DPI, figsize: Optional[tuple[float, float]] = None) -> Path:
    """An annotated confusion heat map (rows true, columns predicted); a PNG.

    Cells show the count and its share of the row (see confusion_annotations) and are shaded by
    that share. matrix is (K, K), or (K, K + 1) when the last column counts objects classified as
    unknown (labelled `unknown_label`). The title gets the accuracy: the diagonal over all
    objects, unknowns counting as errors. labels name the K categories in row order.

    Returns the path of the PNG.
    """
    out = _png_path(path)
    m = _counts(matrix)
    K, C = m.shape
    if isinstance(labels, str) or not isinstance(labels, Sequence) or len(labels) != K:
        raise ValueError(f"labels: expected {K} category names (one per matrix row), got "
                         f"{labels!r:.80}")
    if any(not str(lab) for lab in labels):
        raise ValueError(f"labels: every label must be a non-empty string, got {labels!r:.80}")
    _check_dpi_figsize(dpi, figsize)
    text = confusion_annotations(m)
    pct = row_percentages(m)
    totals = m.sum(axis=1)
    n = int(totals.sum())
    correct = int(np.trace(m[:, :K]))
    acc = f"accuracy {100.0 * correct / n:.2f}% ({correct}/{n})" if n else "no objects"

    if figsize is None:
        longest = max(len(str(s)) for s in list(labels) + [unknown_label])
        figsize = (1.6 + 0.075 * longest + 0.82 * C + 0.9, 1.4 + 0.06 * longest + 0.62 * K)
    fig = _figure(tuple(figsize), dpi)
    ax = fig.add_subplot(1, 1, 1)
    im = ax.imshow(pct, cmap="Blues", vmin=0, vmax=100, aspect="auto", interpolation="nearest")
    for r in range(K):
        for c in range(C):
            if m[r, c] == 0:
                ax.text(c, r, "0", ha="center", va="center", fontsize=7, color="0.72")
            else:
                ax.text(c, r, text[r][c], ha="center", va="center", fontsize=7.5,
                        color="white" if pct[r, c] > 55 else "0.1",
                        fontweight="bold" if r == c else "normal", linespacing=1.15)
    cols = [str(s) for s in labels] + ([unknown_label] if C > K else [])
    ax.set_xticks(range(C), cols, rotation=35, ha="right", rotation_mode="anchor", fontsize=8)
    ax.set_yticks(range(K), [f"{lab} ({t})" for lab, t in zip(labels, totals)], fontsize=8)
    if C > K:
        ax.get_xticklabels()[-1].set_fontstyle("italic")
        ax.axvline(K - 0.5, color="0.35", linewidth=1.2)
    ax.set_xticks(np.arange(-0.5, C, 1), minor=True)
    ax.set_yticks(np.arange(-0.5, K, 1), minor=True)
    ax.grid(which="minor", color="white", linewidth=1.5)
    ax.tick_params(which="minor", length=0)
    ax.tick_params(which="major", length=0)
    for s in ax.spines.values():
        s.set_visible(False)
    ax.set_xlabel("predicted category", fontsize=9)
    ax.set_ylabel("true category (objects)", fontsize=9)
    ax.set_title(f"{title}\n{acc}" if title else acc, fontsize=10)
    cb = fig.colorbar(im, ax=ax, shrink=0.85, aspect=25, pad=0.02)
    cb.set_label("share of row [%]", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    return _save(fig, out)


# ----------------------------------------------------------------------------------------------
# Timings


def plot_timings(path: PathLike, stages: Mapping[str, Sequence[float]],
                 title: str = "Time per stage", *, log: Optional[bool] = None,
                 dpi: float = DPI, figsize: Optional[tuple[float, float]] = None) -> Path:
    """Median time per stage as horizontal bars with p10-p90 whiskers, in milliseconds; a PNG.

    stages maps a stage name to its measured durations in seconds (first stage drawn at the
    top). log=None picks a log scale when the largest p90 is over 100 times the smallest non-zero
    median. Default figsize is 8 inches wide by 0.9 + 0.42 per stage (at least 3) high.

    Returns the path of the PNG.
    """
    out = _png_path(path)
    if not isinstance(stages, Mapping) or not stages:
        raise ValueError(f"stages: expected a non-empty dict of stage name -> seconds, got "
                         f"{stages!r:.80}")
    names, med, p10, p90, counts = [], [], [], [], []
    for name, values in stages.items():
        try:
            v = np.asarray(values, dtype=float).reshape(-1) * 1e3
        except (TypeError, ValueError) as e:
            raise ValueError(f"stages[{name!r}]: expected a list of seconds, got "
                             f"{values!r:.80}") from e
        if len(v) == 0 or not np.all(np.isfinite(v)) or np.any(v < 0):
            raise ValueError(f"stages[{name!r}]: expected at least one finite non-negative "
                             f"duration in seconds, got {values!r:.80}")
        lo, mid, hi = np.percentile(v, [10, 50, 90])
        names.append(str(name))
        med.append(mid)
        p10.append(lo)
        p90.append(hi)
        counts.append(len(v))
    med_a, lo_a, hi_a = np.array(med), np.array(p10), np.array(p90)
    _check_dpi_figsize(dpi, figsize)
    positive = med_a[med_a > 0]
    if log is None:
        log = bool(len(positive) and hi_a.max() > 100 * positive.min())

    from matplotlib.ticker import FuncFormatter

    S = len(names)
    fig = _figure(tuple(figsize) if figsize is not None else (8.0, max(3.0, 0.9 + 0.42 * S)), dpi)
    ax = fig.add_subplot(1, 1, 1)
    y = np.arange(S)
    if log:
        floor = 10 ** math.floor(math.log10(max(min(lo_a[lo_a > 0].min() if np.any(lo_a > 0)
                                                    else 1e-3, positive.min()
                                                    if len(positive) else 1e-3), 1e-6)))
        left = floor
        ax.set_xscale("log")
    else:
        floor, left = 0.0, 0.0
    shown = np.maximum(med_a, floor if log else 0.0)
    ax.barh(y, shown - left, left=left, height=0.6, color="#4c78a8", zorder=2)
    ax.errorbar(shown, y, xerr=[shown - np.maximum(lo_a, floor if log else 0.0),
                                np.maximum(hi_a, floor if log else 0.0) - shown],
                fmt="none", ecolor="0.2", elinewidth=1.0, capsize=3, zorder=3)
    right = float(np.maximum(hi_a, shown).max())
    for k in range(S):
        ax.annotate(f"{_fmt_ms(med_a[k])} ms", (max(hi_a[k], shown[k]), y[k]),
                    xytext=(5, 0), textcoords="offset points", va="center", fontsize=7.5)
    ax.set_yticks(y, [f"{s}  (n={c})" for s, c in zip(names, counts)], fontsize=8)
    ax.invert_yaxis()
    if log:
        ax.set_xlim(floor, right * 3.0)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    else:
        ax.set_xlim(0, right * 1.18 if right > 0 else 1.0)
    ax.set_xlabel("time [ms] (bar: median, whiskers: p10-p90)", fontsize=8)
    ax.tick_params(axis="x", labelsize=7)
    ax.tick_params(axis="y", length=0)
    ax.grid(True, axis="x", color="0.9", linewidth=0.6, which="both" if log else "major")
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    ax.set_title(title, fontsize=10)
    return _save(fig, out)


def _fmt_ms(v: float) -> str:
    if v >= 100:
        return f"{v:.0f}"
    if v >= 10:
        return f"{v:.1f}"
    return f"{v:.2f}"


# ----------------------------------------------------------------------------------------------
# Markdown and HTML pages


def _fmt_float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    if x == 0:
        return "0"
    a = abs(x)
    if a >= 1e4:
        return f"{x:.0f}"
    if a >= 1e-3:
        return f"{x:.4g}"
    return f"{x:.3g}"


def format_cell(value: Any) -> str:
    """A table cell as text: integers as they are, floats to 4 significant digits (no exponent
    from 1e-3 to 1e4, no decimals above), bools as yes/no, None as an empty cell; line breaks
    become spaces."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return _fmt_float(float(value))
    return str(value).replace("\r\n", " ").replace("\n", " ")


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _table_parts(headers: Sequence[Any], rows: Sequence[Sequence[Any]], align: Any,
                 where: str = "") -> tuple[list[str], list[list[str]], list[str]]:
    if isinstance(headers, str) or not isinstance(headers, Sequence) or not headers:
        raise ValueError(f"{where}headers: expected a non-empty list of column names, got "
                         f"{headers!r:.80}")
    ncol = len(headers)
    if isinstance(rows, str) or not isinstance(rows, Sequence):
        raise ValueError(f"{where}rows: expected a list of rows, got {type(rows).__name__}")
    for i, r in enumerate(rows):
        if isinstance(r, str) or not isinstance(r, Sequence) or len(r) != ncol:
            raise ValueError(f"{where}rows[{i}]: expected {ncol} cells (one per header), got "
                             f"{r!r:.80}")
    if align is None:
        # Numbers line up on the right; a column counts as numeric when all its filled cells are.
        al = []
        for c in range(ncol):
            filled = [r[c] for r in rows if r[c] is not None]
            al.append("r" if filled and all(_is_number(v) for v in filled) else "l")
    else:
        al = list(align)
        if len(al) != ncol or any(a not in ("l", "r", "c") for a in al):
            raise ValueError(f"{where}align: expected {ncol} of 'l', 'r', 'c', got {align!r}")
    head = [format_cell(h) for h in headers]
    body = [[format_cell(v) for v in r] for r in rows]
    return head, body, al


def markdown_table(headers: Sequence[Any], rows: Sequence[Sequence[Any]],
                   align: Optional[Union[str, Sequence[str]]] = None) -> str:
    """A GitHub-flavoured markdown table with padded columns, cells formatted by format_cell.

    align gives 'l', 'r' or 'c' per column (a string like "lrr" or a list); None right-aligns the
    columns whose cells are all numbers. Ends with a newline.
    """
    head, body, al = _table_parts(headers, rows, align)
    # A pipe inside a cell would end it.
    head = [h.replace("|", "\\|") for h in head]
    body = [[v.replace("|", "\\|") for v in r] for r in body]
    width = [max(3, len(head[c]), *(len(r[c]) for r in body)) for c in range(len(head))]

    def line(cells: Sequence[str]) -> str:
        return "| " + " | ".join(s.rjust(w) if a == "r" else s.center(w) if a == "c" else
                                 s.ljust(w) for s, w, a in zip(cells, width, al)) + " |"

    rule = {"l": lambda w: ":" + "-" * (w - 1), "r": lambda w: "-" * (w - 1) + ":",
            "c": lambda w: ":" + "-" * (w - 2) + ":"}
    lines = [line(head), "| " + " | ".join(rule[a](w) for a, w in zip(al, width)) + " |"]
    lines += [line(r) for r in body]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Section:
    """One section of a report page: a heading, then text, a table and pictures, in that order.

    text is markdown (paragraphs, "- " lists, ``` fenced blocks, `code`, **bold**); table is
    (headers, rows) as for markdown_table; images are PNG paths, relative to the report folder
    or absolute.
    """

    title: str
    text: str = ""
    table: Optional[tuple[Sequence[Any], Sequence[Sequence[Any]]]] = None
    images: Sequence[PathLike] = ()


def _inline_html(s: str) -> str:
    s = html.escape(s, quote=False)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    return re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)


_BULLET = re.compile(r"^\s*[-*] ")


def _text_html(text: str) -> list[str]:
    out: list[str] = []
    lines = text.strip("\n").splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.strip().startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].strip().startswith("```"):
                j += 1
            out.append("<pre>" + html.escape("\n".join(lines[i + 1:j]), quote=False) + "</pre>")
            i = j + 1
        elif _BULLET.match(line):
            items = []
            while i < len(lines) and _BULLET.match(lines[i]):
                items.append("<li>" + _inline_html(_BULLET.sub("", lines[i])) + "</li>")
                i += 1
            out.append("<ul>" + "".join(items) + "</ul>")
        elif not line.strip():
            i += 1
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not lines[i].strip().startswith("```") \
                    and not _BULLET.match(lines[i]):
                para.append(lines[i].strip())
                i += 1
            out.append("<p>" + _inline_html(" ".join(para)) + "</p>")
    return out


def _table_html(head: list[str], body: list[list[str]], al: list[str]) -> str:
    side = {"l": "left", "r": "right", "c": "center"}

    def cell(tag: str, s: str, a: str) -> str:
        return f'<{tag} style="text-align:{side[a]}">{html.escape(s)}</{tag}>'

    rows = ["<tr>" + "".join(cell("th", s, a) for s, a in zip(head, al)) + "</tr>"]
    rows += ["<tr>" + "".join(cell("td", s, a) for s, a in zip(r, al)) + "</tr>" for r in body]
    return "<table>\n" + "\n".join(rows) + "\n</table>"


_CSS = ("body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;max-width:1200px;"
        "margin:2em auto;padding:0 1em;color:#222;line-height:1.45}"
        "table{border-collapse:collapse;margin:1em 0;font-size:0.92em}"
        "th,td{border:1px solid #d0d0d0;padding:0.3em 0.7em}th{background:#f3f3f3}"
        "img{max-width:100%;height:auto;display:block;margin:0.8em 0}"
        "pre{background:#f6f6f6;padding:0.7em;overflow-x:auto}code{background:#f3f3f3}"
        "h2{border-bottom:1px solid #e3e3e3;padding-bottom:0.2em;margin-top:1.6em}")


def write_report(folder: PathLike, title: str, sections: Sequence[Section]) -> Path:
    """Writes folder/index.md and folder/index.html (the same content) and returns index.md.

    Pictures are referenced relative to the folder (absolute paths are rewritten relative to it)
    and must exist when the page is written. The folder is created if missing; the pages are a
    pure function of the arguments (no dates), so the same run gives the same files.
    """
    if not isinstance(title, str) or not title.strip():
        raise ValueError(f"title: expected a non-empty string, got {title!r}")
    if isinstance(sections, Section) or not isinstance(sections, Sequence):
        raise ValueError(f"sections: expected a list of Section, got {type(sections).__name__}")
    root = Path(folder)
    md = [f"# {title.strip()}", ""]
    body = [f"<h1>{html.escape(title.strip())}</h1>"]
    for i, s in enumerate(sections):
        if not isinstance(s, Section):
            raise ValueError(f"sections[{i}]: expected a Section, got {type(s).__name__}")
        if not isinstance(s.title, str) or not s.title.strip():
            raise ValueError(f"sections[{i}].title: expected a non-empty string, got "
                             f"{s.title!r}")
        md += [f"## {s.title.strip()}", ""]
        body.append(f"<h2>{html.escape(s.title.strip())}</h2>")
        if s.text.strip():
            md += [s.text.strip("\n"), ""]
            body += _text_html(s.text)
        if s.table is not None:
            if not isinstance(s.table, Sequence) or len(s.table) != 2:
                raise ValueError(f"sections[{i}].table: expected (headers, rows), got "
                                 f"{s.table!r:.80}")
            head, rows, al = _table_parts(s.table[0], s.table[1], None, f"sections[{i}].table ")
            md += [markdown_table(s.table[0], s.table[1]), ""]
            body.append(_table_html(head, rows, al))
        images = (s.images,) if isinstance(s.images, (str, os.PathLike)) else s.images
        for j, img in enumerate(images):
            p = Path(img)
            full = p if p.is_absolute() else root / p
            if not full.is_file():
                raise ValueError(f"sections[{i}].images[{j}]: no file at {str(full)!r}")
            rel = Path(os.path.relpath(full.resolve(), root.resolve())).as_posix()
            url = urllib.parse.quote(rel)
            alt = full.stem.replace("_", " ")
            md += [f"![{alt}]({url})", ""]
            body.append(f'<img src="{html.escape(url)}" alt="{html.escape(alt)}">')
    root.mkdir(parents=True, exist_ok=True)
    index = root / "index.md"
    index.write_text("\n".join(md).rstrip("\n") + "\n", encoding="utf-8")
    page = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
            f"<title>{html.escape(title.strip())}</title>", f"<style>{_CSS}</style>", "</head>",
            "<body>", *body, "</body>", "</html>"]
    (root / "index.html").write_text("\n".join(page) + "\n", encoding="utf-8")
    return index
