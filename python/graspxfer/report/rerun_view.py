"""A plan in 3-D: a rerun recording (.rrd) of the scene, the objects, every candidate grasp and the
gripper where the robot will put it, to turn around in the rerun viewer (``rerun plan.rrd``).

rerun-sdk (the optional extra ``graspxfer[viz]``, tested with 0.47) is imported inside
``write_rerun`` only; without it the call raises graspxfer.MissingDependencyError naming the extra.
Nothing is shown and no viewer is started: the recording is built in memory on a private
``RecordingStream`` (two calls, or two threads, never share one) and written whole or not at all.

Every entity is static (a plan is one moment) and in one frame, the robot base (z up) by default or
the camera's (x right, y down, z forward); coordinates are metres. The entity paths:

``plan``                     TextDocument: status, message, chosen object and grasp, joints (rad).
``scene/points``             Points3D: every finite point of ``scene_cloud``, grey.
``objects/<k>/cloud``        Points3D: cluster k (segmentation order; k = 0 for a GraspPlan),
                             coloured by its recognised category, labelled "k: category".
``objects/<k>/model``        Points3D: the completed model (observed rows in the category colour,
                             predicted rows lighter), or the model sampled grasps were scored on.
``objects/<k>/candidates/<i>``  LineStrips3D: candidate i of that object's plan as one strip, the
                             gripper's outline (finger, palm, stem, palm, finger) at its pose;
                             executable-so-far ones coloured by rank score within the plan (green
                             highest, red lowest), rejected or infeasible ones grey; the label says
                             which (``chosen``, ``not tried``, ``rejected: ...``, ``infeasible: ...``).
``grasp/gripper``            Boxes3D: palm, finger at -y, finger at +y of the config's GripperModel
                             opened for the chosen width, at the chosen (refined) grasp pose.
``robot/base``, ``robot/flange``, ``camera``  Arrows3D: the frame's x, y, z axes (red, green,
                             blue), 0.1 m long; the flange at the pose IK solved.

>>> from graspxfer import report                                                      # doctest: +SKIP
>>> report.write_rerun("out/plan.rrd", plan, object_cloud=cloud, config=planner.config)  # doctest: +SKIP
"""

from __future__ import annotations

import os
import uuid
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ._common import PathLike, _points, _pose, _transform

__all__ = ["ENTITY_PATHS", "gripper_boxes", "score_colour", "write_rerun"]

#: The entity paths a recording can hold; <k> is an object, <i> a candidate (see the module doc).
ENTITY_PATHS = (
    "plan",
    "scene/points",
    "objects/<k>/cloud",
    "objects/<k>/model",
    "objects/<k>/candidates/<i>",
    "grasp/gripper",
    "robot/base",
    "robot/flange",
    "camera",
)

AXIS_LENGTH = 0.1  # m, the drawn frames' arrows
_GREY = (150, 150, 150)
_SCENE = (190, 190, 190)
_CHOSEN = (214, 39, 40)  # the chosen gripper's boxes
_UNKNOWN = (120, 120, 120)
# Category colours: distinct from the score ramp's red and green, which the grasps use.
_PALETTE = (
    (31, 119, 180),
    (255, 127, 14),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
    (57, 59, 121),
    (156, 158, 222),
    (99, 121, 57),
)
_RAMP = ((215, 48, 39), (254, 224, 139), (26, 152, 80))  # score low, middle, high


# ----------------------------------------------------------------------------------------------
# What is drawn: plain arrays, built before rerun is imported


@dataclass
class _Candidate:
    strip: np.ndarray  # (7, 3) gripper outline in the view frame
    score: float  # rank score (-1 when rejected)
    status: str  # "chosen", "feasible", "not tried", "rejected: ...", "infeasible: ..."
    executable: bool  # not ruled out by quality or by the orientation search
    label: str


@dataclass
class _Object:
    cloud: np.ndarray
    category: str
    label: str
    model: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    model_observed: int = 0  # the first rows of model that were observed
    candidates: list = field(default_factory=list)


def _rerun():
    try:
        import rerun as rr
    except ImportError as e:
        from .._deps import MissingDependencyError

        raise MissingDependencyError(
            "graspxfer.report.write_rerun needs rerun-sdk: pip install 'graspxfer[viz]'"
        ) from e
    return rr


def _rrd_path(path: Any) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path: expected a file name (str or os.PathLike), got {type(path).__name__}")
    p = Path(os.fsdecode(path))
    if p.suffix.lower() != ".rrd":
        raise ValueError(f"path: expected a file name ending in .rrd, got {str(path)!r}")
    return p


def _finite_rows(name: str, cloud: Any) -> np.ndarray:
    """(N, 3) metres without the NaN rows an organised cloud has for pixels without depth."""
    raw = np.asarray(cloud, dtype=float) if cloud is not None else np.zeros((0, 3))
    if raw.ndim == 2 and raw.shape[1] == 3:
        raw = raw[np.isfinite(raw).all(axis=1)]
    return _points(name, raw, allow_empty=True)


def _frame(frame: Optional[str], config: Any) -> tuple[str, np.ndarray]:
    """The view frame's name and T_frame_camera."""
    if frame is None:
        frame = "camera" if config is None else "base"
    if frame not in ("base", "camera"):
        raise ValueError(f"frame: expected 'base' or 'camera', got {frame!r}")
    if frame == "camera":
        return frame, np.eye(4)
    if config is None:
        raise ValueError(
            "config: frame='base' needs the PlannerConfig (its T_base_camera); "
            "pass config=planner.config or frame='camera'"
        )
    return frame, _pose("config.T_base_camera", config.T_base_camera)


def _gripper_outline(gripper: Any, T: np.ndarray, width: float) -> np.ndarray:
    """One polyline through the gripper's inner finger faces, palm face and palm back, in the frame
    of T (T_frame_grasp): fingertip -y, finger base -y, palm centre, palm back, palm centre, finger
    base +y, fingertip +y; 7 points, from the same boxes the collision check uses."""
    palm, neg, pos = _boxes_by_part(gripper.boxes(width))
    pts = []
    for box in (neg, pos):
        c, s = np.asarray(box.T_grasp_box)[:3, 3], np.asarray(box.size)
        y = c[1] - np.sign(c[1]) * s[1] / 2  # the pad face, towards the object
        pts.append(([0.0, y, c[2] + s[2] / 2], [0.0, y, c[2] - s[2] / 2]))
    pc, ps = np.asarray(palm.T_grasp_box)[:3, 3], np.asarray(palm.size)
    front, back = [0.0, 0.0, pc[2] + ps[2] / 2], [0.0, 0.0, pc[2] - ps[2] / 2]
    local = np.array([pts[0][0], pts[0][1], front, back, front, pts[1][1], pts[1][0]], dtype=float)
    return _transform(T, local)


def _boxes_by_part(boxes: list) -> tuple[Any, Any, Any]:
    by = {int(b.part): b for b in boxes}  # GripperPart: Palm 0, FingerNegative 1, FingerPositive 2
    return by[0], by[1], by[2]


def _candidate_states(plan: Any, executed: bool) -> list[tuple[str, bool]]:
    """(status, executable) per candidate: quality's rejection first, then the orientation search.
    executed: this object's plan is the one to execute (not another object of the scene)."""
    reports = {int(r.index): r for r in plan.orientation_search.candidates}
    chosen = int(plan.chosen)
    out = []
    for i, c in enumerate(plan.candidates):
        r = reports.get(i)
        if c.rejection:
            out.append((f"rejected: {c.rejection}", False))
        elif i == chosen:
            out.append(("chosen" if executed else "feasible (another object was chosen)", True))
        elif r is None:
            out.append(("not tried", True))
        elif r.skipped or not r.feasible:
            out.append((f"infeasible: {r.reason or 'not searched'}", False))
        else:
            out.append(("feasible", True))
    return out


def _object(
    k: Optional[int], cloud: np.ndarray, plan: Any, T: np.ndarray, gripper: Any, executed: bool = True
) -> _Object:
    """One object's drawing: its cloud, model and candidates in the view frame (T = T_frame_camera);
    executed: its plan is the one to execute."""
    head = "" if k is None else f"{k}: "
    if plan is None:
        return _Object(_transform(T, cloud), "not planned", f"{head}not planned")
    category = str(plan.category or "unknown")
    label = f"{head}{category}" + ("" if plan.ok() else f" ({plan.status})")
    obj = _Object(_transform(T, cloud), category, label)
    comp = plan.completion
    model = np.asarray(comp.points, dtype=float).reshape(-1, 3)
    obj.model_observed = int(comp.observed_count)
    if len(model) == 0:
        sampled = plan.sampled_model
        model = np.asarray(sampled.points, dtype=float).reshape(-1, 3)
        obj.model_observed = int(sampled.observed_count)
    obj.model = _transform(T, model[np.isfinite(model).all(axis=1)])
    for i, (c, (status, ok)) in enumerate(zip(plan.candidates, _candidate_states(plan, executed))):
        g = c.grasp
        strip = _gripper_outline(gripper, T @ np.asarray(g.pose, dtype=float), float(g.width))
        score = float(c.rank_score)
        obj.candidates.append(_Candidate(strip, score, status, ok, f"{i} {g.name}: {score:.3g}, {status}"))
    return obj


@dataclass
class _Drawing:
    frame: str
    T_frame_camera: np.ndarray
    scene: np.ndarray
    objects: list
    text: str
    gripper: Any  # the GripperModel drawn
    chosen: Optional[tuple] = None  # (T_frame_grasp, width)
    T_frame_flange: Optional[np.ndarray] = None
    T_frame_base: Optional[np.ndarray] = None


def _plan_summary(plan: Any, chosen: Any, k: Optional[int]) -> str:
    """Markdown: the plan's status and message; the chosen object (objects/<k>), grasp and joints."""
    lines = [f"# {plan.status}", "", str(plan.message)]
    if chosen is not None:
        where = f"object {k} ({chosen.category})" if k is not None else chosen.category
        joints = ", ".join(f"{float(q):.4f}" for q in np.asarray(chosen.joints).ravel())
        lines += [
            "",
            f"chosen: {where}, grasp {chosen.grasp.name}, width {float(chosen.grasp.width):.4f} m",
            "",
            f"joints (rad): {joints}",
        ]
    return "\n".join(lines)


def _drawing(plan: Any, scene_cloud: Any, object_cloud: Any, config: Any, frame: Optional[str]) -> _Drawing:
    from ..collision import GripperModel
    from ..planner import GraspPlan, PlannerConfig, ScenePlan

    if not isinstance(plan, (GraspPlan, ScenePlan)):
        raise TypeError(f"plan: expected a GraspPlan or a ScenePlan, got {type(plan).__name__}")
    if config is not None and not isinstance(config, PlannerConfig):
        raise TypeError(f"config: expected None or a PlannerConfig, got {type(config).__name__}")
    name, T = _frame(frame, config)
    gripper = config.gripper if config is not None else GripperModel()
    scene = _transform(T, _finite_rows("scene_cloud", scene_cloud))
    if isinstance(plan, ScenePlan):
        plans = dict(zip((int(i) for i in plan.object_indices), plan.objects))
        k = int(plan.object_indices[plan.chosen_object]) if plan.ok() else None
        objects = [
            _object(j, np.asarray(s.cloud, dtype=float), plans.get(j), T, gripper, j == k)
            for j, s in enumerate(plan.segmentation.objects)
        ]
        chosen_plan = plan.chosen() if plan.ok() else None
        text = _plan_summary(plan, chosen_plan, k)
    else:
        if object_cloud is None:
            raise ValueError("object_cloud: needed to draw a GraspPlan (the cloud it was planned on)")
        objects = [_object(0, _finite_rows("object_cloud", object_cloud), plan, T, gripper)]
        chosen_plan = plan if plan.ok() else None
        text = _plan_summary(plan, chosen_plan, None)
    if len(scene) == 0 and not any(len(o.cloud) for o in objects):
        raise ValueError("plan: nothing to draw (no scene cloud and no object points)")
    d = _Drawing(name, T, scene, objects, text, gripper)
    if chosen_plan is not None:
        T_camera_grasp = np.asarray(chosen_plan.T_camera_grasp, dtype=float)
        d.chosen = (T @ T_camera_grasp, float(chosen_plan.grasp.width))
        # T_base_camera from the plan itself, so the camera frame needs no config either.
        T_base_camera = np.asarray(chosen_plan.T_base_grasp, dtype=float) @ np.linalg.inv(T_camera_grasp)
        d.T_frame_base = T @ np.linalg.inv(T_base_camera)
        d.T_frame_flange = d.T_frame_base @ np.asarray(chosen_plan.T_base_flange, dtype=float)
    elif config is not None:
        d.T_frame_base = T @ np.linalg.inv(_pose("config.T_base_camera", config.T_base_camera))
    return d


# ----------------------------------------------------------------------------------------------
# Colours


def _category_colours(categories: list) -> dict:
    """A colour per category, from the name's CRC so a category keeps its colour from one
    recording to the next; two categories of one plan never share one (the later in name order
    moves to the next free colour)."""
    out, taken = {}, set()
    for c in sorted(set(categories)):
        if c in ("unknown", "not planned"):
            out[c] = _UNKNOWN
            continue
        k = zlib.crc32(c.encode("utf-8")) % len(_PALETTE)
        for step in range(len(_PALETTE)):
            if (k + step) % len(_PALETTE) not in taken:
                k = (k + step) % len(_PALETTE)
                break
        taken.add(k)
        out[c] = _PALETTE[k]
    return out


def score_colour(t: float) -> tuple[int, int, int]:
    """RGB of a score position t in [0, 1] on the red (0) - yellow (0.5) - green (1) ramp."""
    t = min(1.0, max(0.0, float(t)))
    a, b, u = (_RAMP[0], _RAMP[1], 2 * t) if t <= 0.5 else (_RAMP[1], _RAMP[2], 2 * t - 1)
    return tuple(int(round(x + (y - x) * u)) for x, y in zip(a, b))


def _candidate_colours(cands: list) -> list:
    """Executable candidates by rank score within their plan (highest green, lowest red; a single
    or all-equal score is green), the others grey."""
    scores = [c.score for c in cands if c.executable and np.isfinite(c.score)]
    lo, hi = (min(scores), max(scores)) if scores else (0.0, 1.0)
    out = []
    for c in cands:
        if not c.executable or not np.isfinite(c.score):
            out.append(_GREY)
        else:
            out.append(score_colour((c.score - lo) / (hi - lo) if hi > lo else 1.0))
    return out


def _lighter(rgb: tuple, amount: float = 0.55) -> tuple:
    return tuple(int(round(x + (255 - x) * amount)) for x in rgb)


def _quaternion_xyzw(R: np.ndarray) -> list:
    """The unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method: the largest of
    the four candidates' squares is divided by, so no branch loses precision)."""
    m = R
    tr = float(np.trace(m))
    cands = [tr, m[0, 0], m[1, 1], m[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
    elif k == 1:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif k == 2:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s]
    q = np.asarray(q, dtype=float)
    return (q / np.linalg.norm(q)).tolist()


def gripper_boxes(gripper: Any, T_frame_grasp: Any, width: float) -> tuple[np.ndarray, np.ndarray, list]:
    """The GripperModel's boxes (palm, finger -y, finger +y) opened for `width` m, at T_frame_grasp:
    centres (3, 3) m, half sizes (3, 3) m and (x, y, z, w) quaternions, as grasp/gripper holds them."""
    T = _pose("T_frame_grasp", T_frame_grasp)
    centres, halves, quats = [], [], []
    for b in _boxes_by_part(gripper.boxes(float(width))):
        Tb = T @ np.asarray(b.T_grasp_box, dtype=float)
        centres.append(Tb[:3, 3])
        halves.append(np.asarray(b.size, dtype=float) / 2)
        quats.append(_quaternion_xyzw(Tb[:3, :3]))
    return np.array(centres), np.array(halves), quats


# ----------------------------------------------------------------------------------------------
# The recording


def _log_axes(rec: Any, rr: Any, path: str, T: np.ndarray, label: str) -> None:
    R, t = T[:3, :3], T[:3, 3]
    rec.log(
        path,
        rr.Arrows3D(
            origins=[t, t, t],
            vectors=(AXIS_LENGTH * R.T),
            colors=[(230, 40, 40), (40, 190, 40), (40, 90, 230)],
            labels=[f"{label} x", f"{label} y", f"{label} z"],
            radii=0.002,
        ),
        static=True,
    )


def _log_object(rec: Any, rr: Any, k: int, obj: _Object, colour: tuple) -> None:
    base = f"objects/{k}"
    if len(obj.cloud):
        rec.log(f"{base}/cloud", rr.Points3D(obj.cloud, colors=colour, radii=0.002, labels=obj.label), static=True)
    if len(obj.model):
        n = min(obj.model_observed, len(obj.model))
        cols = np.array([colour] * n + [_lighter(colour)] * (len(obj.model) - n), dtype=np.uint8)
        rec.log(f"{base}/model", rr.Points3D(obj.model, colors=cols, radii=0.0015), static=True)
    for i, (c, col) in enumerate(zip(obj.candidates, _candidate_colours(obj.candidates))):
        rec.log(
            f"{base}/candidates/{i}",
            rr.LineStrips3D(
                [c.strip], colors=[col], labels=[c.label], radii=0.0015 if c.status == "chosen" else 0.0008
            ),
            static=True,
        )


def _recording_bytes(d: _Drawing) -> bytes:
    rr = _rerun()
    rec = rr.RecordingStream("graspxfer", recording_id=uuid.uuid4())
    mem = rec.memory_recording()
    coords = rr.ViewCoordinates.RIGHT_HAND_Z_UP if d.frame == "base" else rr.ViewCoordinates.RDF
    rec.log("/", coords, static=True)
    rec.log("plan", rr.TextDocument(d.text, media_type=rr.MediaType.MARKDOWN), static=True)
    if len(d.scene):
        rec.log("scene/points", rr.Points3D(d.scene, colors=_SCENE, radii=0.0015), static=True)
    colours = _category_colours([o.category for o in d.objects])
    for k, obj in enumerate(d.objects):
        _log_object(rec, rr, k, obj, colours[obj.category])
    if d.chosen is not None:
        centres, halves, quats = gripper_boxes(d.gripper, *d.chosen)
        rec.log(
            "grasp/gripper",
            rr.Boxes3D(
                centers=centres,
                half_sizes=halves,
                quaternions=[rr.Quaternion(xyzw=q) for q in quats],
                colors=_CHOSEN,
                labels=["palm", "finger -y", "finger +y"],
                radii=0.001,
            ),
            static=True,
        )
    if d.T_frame_base is not None:
        _log_axes(rec, rr, "robot/base", d.T_frame_base, "base")
    if d.T_frame_flange is not None:
        _log_axes(rec, rr, "robot/flange", d.T_frame_flange, "flange")
    _log_axes(rec, rr, "camera", d.T_frame_camera, "camera")
    rec.flush()
    data = mem.drain_as_bytes()
    rec.disconnect()
    return data


def write_rerun(
    path: PathLike,
    plan: Any,
    scene_cloud: Any = None,
    object_cloud: Any = None,
    config: Any = None,
    frame: Optional[str] = None,
) -> Path:
    """Writes a plan as a rerun recording (.rrd) to look at in 3-D; the entity paths are in the
    module doc (graspxfer.report.rerun_view). Takes what plot_plan takes.

    path : the .rrd file; missing folders are created; written atomically (a temporary beside it,
        then renamed), so a file already there is either kept whole or replaced whole.
    plan : a ScenePlan (every segmented cluster, with the plans of those planned) or a GraspPlan.
    scene_cloud : (N, 3) camera-frame points drawn grey behind the objects; NaN rows (pixels of an
        organised cloud without depth) are left out.
    object_cloud : (N, 3) camera-frame cloud a GraspPlan was planned on (needed for a GraspPlan).
    config : the PlannerConfig the plan was made with: its gripper is drawn and its T_base_camera
        gives the base frame; without it the default GripperModel is drawn.
    frame : "base" (robot base, z up; the default when config is given) or "camera" (the default
        without config).

    Returns the path. Raises TypeError / ValueError naming a bad argument, FileFormatError when the
    file cannot be written, MissingDependencyError without rerun-sdk.
    """
    from .._core import FileFormatError
    from .._files import write_atomically

    out = _rrd_path(path)
    d = _drawing(plan, scene_cloud, object_cloud, config, frame)
    data = _recording_bytes(d)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FileFormatError(f"{out}: cannot create its folder ({e.strerror or e})") from None
    write_atomically(out, data)
    return out
