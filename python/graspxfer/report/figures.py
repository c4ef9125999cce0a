"""Pictures of objects, scenes and plans: point clouds with gripper wireframes, in 3-D and 2-D views.

Every figure is drawn on its own Agg canvas (graspxfer.report._common), never through pyplot.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

from ._common import (
    DPI,
    GraspDrawing,
    PathLike,
    _check_dpi_figsize,
    _check_views,
    _figure,
    _length,
    _png_path,
    _points,
    _pose,
    _save,
    _transform,
)
from ._plan import PlanPicture, plan_picture  # noqa: F401  (re-exported: graspxfer.report imports them here)

_VIEW_TITLES = {
    "iso": "iso view",
    "top": "top view (down -z)",
    "front": "front view (along +y)",
    "side": "side view (along -x)",
}
_PLANE_AXES = {"top": (0, 1), "front": (0, 2), "side": (1, 2)}  # data axes on screen x, y
_DEPTH_AXIS = {"top": 2, "front": 1, "side": 0}  # larger value = nearer the viewer
_DEPTH_SIGN = {"top": 1.0, "front": -1.0, "side": 1.0}
_HIGHLIGHT = "#d62728"  # the chosen grasp in scene pictures
_NO_SCORE = "#8c8c8c"  # a grasp whose score is nan


# ----------------------------------------------------------------------------------------------
# Geometry


def gripper_wireframe(
    T_frame_grasp: Any, width: float, finger_length: float = 0.05, finger_depth: float = 0.02, palm_depth: float = 0.03
) -> list[np.ndarray]:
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
        raise ValueError(
            f"finger_depth: must be shorter than finger_length ({fl}) so the palm "
            f"lies behind the pads, got {finger_depth!r}"
        )
    h, tip, palm = 0.5 * w, fd, fd - fl
    local = np.array(
        [
            [[0, -h, tip], [0, -h, palm]],
            [[0, h, tip], [0, h, palm]],
            [[0, -h, palm], [0, h, palm]],
            [[0, 0, palm], [0, 0, palm - pd]],
            [[-fd / 2, -h, 0], [fd / 2, -h, 0]],
            [[-fd / 2, h, 0], [fd / 2, h, 0]],
        ],
        dtype=float,
    )
    world = local @ T[:3, :3].T + T[:3, 3]
    return [seg.copy() for seg in world]


def _subsample(p: np.ndarray, max_points: int, name: str = "max_points") -> np.ndarray:
    if isinstance(max_points, bool) or not isinstance(max_points, numbers.Integral) or max_points < 1:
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


def _add_views(fig: Figure, views: Sequence[str]) -> list[Any]:
    if "iso" in views and len(views) > 1:
        # Constrained layout does not see a 3-D axes' tick labels, so leave room for them.
        fig.get_layout_engine().set(wspace=0.08)
    return [_add_view(fig, len(views), k, v) for k, v in enumerate(views)]


def _add_view(fig: Figure, n: int, k: int, view: str) -> Any:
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


def _draw_points(
    ax: Any, view: str, p: np.ndarray, colours: Any, size: float, zorder: float = 1.0, label: Optional[str] = None
) -> None:
    """colours: one matplotlib colour, or an (N, 4) RGBA array with one row per point."""
    if len(p) == 0:
        return
    per_point = isinstance(colours, np.ndarray) and colours.ndim == 2
    if view == "iso":
        kw = dict(c=colours) if per_point else dict(color=colours)
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=size, linewidths=0, depthshade=False, zorder=zorder, label=label, **kw)
        return
    i, j = _PLANE_AXES[view]
    # Painter's order: points nearer the viewer are drawn last.
    order = np.argsort(_DEPTH_SIGN[view] * p[:, _DEPTH_AXIS[view]], kind="stable")
    kw = dict(c=colours[order]) if per_point else dict(color=colours)
    ax.scatter(p[order, i], p[order, j], s=size, linewidths=0, zorder=zorder, label=label, **kw)


def _draw_segments(
    ax: Any, view: str, segments: list[np.ndarray], colour: Any, width: float, outline: bool, zorder: float
) -> None:
    from matplotlib.collections import LineCollection
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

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
            ax.add_collection(
                LineCollection(segs[:, :, [i, j]], colors=[c], linewidths=lw, capstyle="round", zorder=z + 2)
            )


def _declutter(fig: Figure, placements: list[tuple[Any, list[Any]]]) -> None:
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


def _draw_text(
    ax: Any, view: str, at: np.ndarray, text: str, bold: bool = False, edge: Any = "0.6", size: float = 7.0
) -> Any:
    box = dict(boxstyle="round,pad=0.2", facecolor="white", alpha=0.85, edgecolor=edge, linewidth=0.6)
    kw = dict(fontsize=size, fontweight="bold" if bold else "normal", ha="center", va="center", bbox=box, zorder=50)
    if view == "iso":
        return ax.text(at[0], at[1], at[2], text, **kw)
    i, j = _PLANE_AXES[view]
    return ax.text(at[i], at[j], text, clip_on=True, **kw)


# ----------------------------------------------------------------------------------------------
# Objects with their grasps


def _is_score(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def plot_object_grasps(
    path: PathLike,
    cloud: Any,
    grasps: Sequence[GraspDrawing],
    title: Optional[str] = None,
    highlight: Optional[int] = None,
    views: Sequence[str] = ("iso", "top"),
    *,
    score_label: str = "grasp quality",
    score_range: Optional[tuple[float, float]] = None,
    T_plot_data: Any = None,
    show_labels: bool = True,
    max_points: int = 20000,
    dpi: float = DPI,
    figsize: Optional[tuple[float, float]] = None,
) -> Path:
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
        raise ValueError(f"grasps: expected a list of (T, width, label, score), got {type(grasps).__name__}")
    if highlight is not None and (
        isinstance(highlight, bool) or not isinstance(highlight, numbers.Integral) or not 0 <= highlight < len(grasps)
    ):
        raise ValueError(f"highlight: expected None or an index in [0, {len(grasps)}), got {highlight!r}")
    frames, widths, labels, values = _grasp_drawings(grasps)
    norm, cmap, colours = _grasp_colours(values, score_range)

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
    axes, placements = _draw_grasp_views(fig, vs, shown, wires, colours, labels, highlight, show_labels, centre, half)
    if norm is not None:
        from matplotlib.cm import ScalarMappable

        cb = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=axes, shrink=0.75, aspect=25, pad=0.02)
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


def _grasp_drawings(grasps: Sequence[GraspDrawing]) -> tuple[list, list, list, list]:
    """The checked (frames, widths, labels, scores or RGBA colours) of plot_object_grasps' grasps."""
    from matplotlib.colors import to_rgba

    frames, widths, labels, values = [], [], [], []
    for k, g in enumerate(grasps):
        if not isinstance(g, Sequence) or isinstance(g, (str, bytes)) or len(g) != 4:
            raise ValueError(f"grasps[{k}]: expected (T, width, label, score or colour), got {g!r:.80}")
        T, w, lab, val = g
        frames.append(_pose(f"grasps[{k}] T", T))
        widths.append(_length(f"grasps[{k}] width", w))
        labels.append(str(lab))
        if not _is_score(val):
            try:
                val = to_rgba(val)
            except (TypeError, ValueError) as e:
                raise ValueError(f"grasps[{k}]: expected a score or a matplotlib colour, got {val!r}") from e
        values.append(val)
    return frames, widths, labels, values


def _grasp_colours(values: list, score_range: Optional[tuple[float, float]]) -> tuple[Any, Any, list]:
    """(Normalize of the scores or None, the viridis colour map, one colour per grasp) of plot_object_grasps."""
    import matplotlib
    from matplotlib.colors import Normalize

    scores = np.array([float(v) for v in values if _is_score(v)])
    finite = scores[np.isfinite(scores)]
    norm = None
    if len(finite):
        if score_range is not None:
            lo, hi = (float(x) for x in score_range)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"score_range: expected (vmin, vmax) with vmin < vmax, got {score_range!r}")
        else:
            lo, hi = float(finite.min()), float(finite.max())
            if hi - lo < 1e-12:
                lo, hi = lo - 0.5, hi + 0.5
        norm = Normalize(lo, hi)
    cmap = matplotlib.colormaps["viridis"]
    colours = [
        (_NO_SCORE if not math.isfinite(float(v)) else cmap(norm(float(v)))) if _is_score(v) else v for v in values
    ]
    return norm, cmap, colours


def _draw_grasp_views(fig, vs, shown, wires, colours, labels, highlight, show_labels, centre, half):
    """Draws plot_object_grasps' views; (their axes, the labels of each 2-D view for _declutter)."""
    order = [k for k in range(len(wires)) if k != highlight] + ([highlight] if highlight is not None else [])
    axes = _add_views(fig, vs)
    placements = []
    for ax, view in zip(axes, vs):
        _draw_points(ax, view, shown, _height_colours(shown), 2.0 if view == "iso" else 2.5)
        texts = []
        for k in order:
            chosen = k == highlight
            _draw_segments(ax, view, wires[k], colours[k], 3.0 if chosen else 1.4, chosen, 10.0 if chosen else 5.0)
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
    return axes, placements


# ----------------------------------------------------------------------------------------------
# Scenes


def plot_scene(
    path: PathLike,
    scene_cloud: Any,
    clusters: Sequence[Any],
    labels: Sequence[str],
    chosen: Optional[tuple[Any, float]] = None,
    *,
    title: Optional[str] = None,
    views: Sequence[str] = ("iso", "top"),
    T_plot_data: Any = None,
    max_points: int = 30000,
    dpi: float = DPI,
    figsize: Optional[tuple[float, float]] = None,
) -> Path:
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
        raise ValueError(f"clusters: expected a list of (N_i, 3) arrays, got {type(clusters).__name__}")
    objs = [_points(f"clusters[{i}]", c) for i, c in enumerate(clusters)]
    if isinstance(labels, str) or not isinstance(labels, Sequence) or len(labels) != len(objs):
        raise ValueError(f"labels: expected one label per cluster ({len(objs)}), got {labels!r:.80}")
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
            handles = (
                [Line2D([], [], ls="", marker="o", ms=4, color="#c8c8c8", label="scene (not clustered)")]
                if len(scene)
                else []
            )
            if wire is not None:
                handles.append(Line2D([], [], color=_HIGHLIGHT, lw=2.6, label="chosen grasp"))
            if handles:
                ax.legend(handles=handles, fontsize=7, loc="lower right", framealpha=0.9)
    fig.suptitle(title or f"Scene: {len(objs)} cluster{'s' if len(objs) != 1 else ''}", fontsize=10)
    _declutter(fig, placements)
    return _save(fig, out)


# ----------------------------------------------------------------------------------------------
# Plans: what was seen, what it was taken for, and why it failed


def plot_plan(
    path: PathLike,
    plan: Any,
    scene_cloud: Any = None,
    object_cloud: Any = None,
    T_plot_camera: Any = None,
    **kwargs: Any,
) -> Path:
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
