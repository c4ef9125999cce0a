"""The cell around the planner: calibration files in, MoveIt-shaped grasps out (issue 28).

Calibration files (`read_transform`): the pose of the camera in the robot base frame, T_base_camera,
as cells store it:

- an easy_handeye2 ``.calib`` file (YAML: ``parameters`` with the frame names and
  ``calibration_type``, ``transform`` with ``translation`` x y z and ``rotation`` x y z w). An
  eye-on-base calibration is T_robot_base_frame_tracking_base_frame, which is T_base_camera; an
  eye-in-hand one is the camera on the flange (T_effector_camera) and is refused here with a message
  that says so;
- a ROS transform: a ``geometry_msgs/TransformStamped`` as YAML (``header.frame_id``,
  ``child_frame_id``, ``transform``), a ``tf2_msgs/TFMessage`` of them (``transforms:``, as
  ``ros2 topic echo --once /tf_static`` prints it), or the arguments of ``tf2_ros
  static_transform_publisher``: ``x y z qx qy qz qw [frame_id child_frame_id]`` or the flag form
  ``--x X ... --qw W --frame-id F --child-frame-id C``;
- a 4x4 matrix: 16 numbers, row-major (text, or a JSON list).

Quaternions are normalised; a zero or non-finite one, or a matrix whose rotation block is not a
rotation, is a `graspxfer.ConfigError` naming the file. Frame names, when the file has them, are
checked against the ones the caller expects.

The YAML read here is the subset such files use (block mappings, block lists of mappings, flow
mappings ``{x: 1, y: 2}``, plain and quoted scalars, comments); no anchors, aliases or tags, so no
file can expand. Files are read through one bounded reader (1 MiB).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from ._core import ConfigError
from ._poses import checked_pose
from ._yaml_subset import parse_yaml_subset

__all__ = [
    "CellTransform",
    "read_transform",
    "parse_transform",
    "quaternion_to_matrix",
    "matrix_to_quaternion",
    "write_easy_handeye_calib",
]

PathLike = Union[str, os.PathLike]
_MAX_BYTES = 1 << 20
_ROTATION_TOL = 1e-4


@dataclass(frozen=True)
class CellTransform:
    """A rigid transform read from a cell's file: ``matrix`` = T_parent_child (4x4), the frame
    names when the file gives them, and the format it was read as."""

    matrix: np.ndarray
    parent: Optional[str] = None
    child: Optional[str] = None
    format: str = "matrix"


# ---------------------------------------------------------------------------- rotations


def quaternion_to_matrix(q, where: str = "quaternion") -> np.ndarray:
    """The rotation of a quaternion given as (x, y, z, w), normalised first."""
    q = np.asarray(q, dtype=float).reshape(-1)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise ConfigError(f"{where}: expected 4 finite numbers (x, y, z, w), got {q.tolist()}")
    n = float(np.linalg.norm(q))
    if n < 1e-9:
        raise ConfigError(f"{where}: the quaternion (x, y, z, w) is zero, not a rotation")
    x, y, z, w = q / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(R) -> np.ndarray:
    """(x, y, z, w) of a rotation matrix, w >= 0."""
    R = np.asarray(R, dtype=float)[:3, :3]
    t = np.trace(R)
    if t > 0:
        s = 2.0 * np.sqrt(t + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(max(1.0 + R[i, i] - R[j, j] - R[k, k], 1e-300))
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    q = np.asarray(q)
    return -q if q[3] < 0 else q


def _pose(translation, quaternion, where: str) -> np.ndarray:
    t = np.asarray(translation, dtype=float).reshape(-1)
    if t.shape != (3,) or not np.isfinite(t).all():
        raise ConfigError(f"{where}: translation: expected 3 finite numbers (metres), got {t.tolist()}")
    T = np.eye(4)
    T[:3, :3] = quaternion_to_matrix(quaternion, f"{where}: rotation")
    T[:3, 3] = t
    return T


def _checked_matrix(values, where: str) -> np.ndarray:
    try:
        T = np.asarray(values, dtype=float).reshape(4, 4)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{where}: expected a 4x4 matrix (16 numbers, row-major): {e}") from None
    return checked_pose(T, where, error=ConfigError, tol=_ROTATION_TOL)


# ---------------------------------------------------------------------------- formats


def _numbers(d: Any, keys: str, where: str) -> list:
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: expected a mapping with {', '.join(keys)}, got {type(d).__name__}")
    missing = [k for k in keys if k not in d]
    if missing:
        raise ConfigError(f"{where}: missing {', '.join(missing)}")
    vals = []
    for k in keys:
        v = d[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"{where}.{k}: expected a number, got {v!r}")
        vals.append(float(v))
    return vals


def _from_transform_msg(t: Any, where: str) -> np.ndarray:
    if not isinstance(t, dict):
        raise ConfigError(f"{where}: expected a mapping with translation and rotation")
    return _pose(
        _numbers(t.get("translation"), "xyz", f"{where}.translation"),
        _numbers(t.get("rotation"), "xyzw", f"{where}.rotation"),
        where,
    )


def _from_yaml(doc: Any, where: str) -> CellTransform:
    if not isinstance(doc, dict):
        raise ConfigError(f"{where}: expected a calibration (parameters + transform) or a TransformStamped")
    if "parameters" in doc and "transform" in doc:  # easy_handeye2
        p = doc["parameters"] if isinstance(doc["parameters"], dict) else {}
        kind = str(p.get("calibration_type", "eye_in_hand" if p.get("eye_on_hand") else "eye_on_base"))
        if p.get("eye_on_hand") is True:
            kind = "eye_in_hand"
        T = _from_transform_msg(doc["transform"], f"{where}: transform")
        if kind != "eye_on_base":
            raise ConfigError(
                f"{where}: an {kind} calibration: the camera rides on "
                f"'{p.get('robot_effector_frame', 'the flange')}' (T_effector_camera), so T_base_camera "
                "changes with the joints; plan with an eye-on-base calibration or compose "
                "T_base_camera = T_base_flange(joints) @ T_flange_camera yourself"
            )
        return CellTransform(T, p.get("robot_base_frame"), p.get("tracking_base_frame"), "easy_handeye2")
    if "transform" in doc:  # geometry_msgs/TransformStamped
        header = doc.get("header") if isinstance(doc.get("header"), dict) else {}
        T = _from_transform_msg(doc["transform"], f"{where}: transform")
        return CellTransform(T, header.get("frame_id"), doc.get("child_frame_id"), "TransformStamped")
    raise ConfigError(
        f"{where}: expected an easy_handeye2 calibration (parameters, transform), a TransformStamped "
        "(header, child_frame_id, transform) or a TFMessage (transforms)"
    )


def _from_tf_message(doc: dict, parent: Optional[str], child: Optional[str], where: str) -> CellTransform:
    """The transform of a tf2_msgs/TFMessage: its only one, or the one between the expected frames."""
    ts = doc["transforms"]
    if not isinstance(ts, list) or not ts:
        raise ConfigError(f"{where}: transforms: expected a non-empty list of TransformStamped")
    got = [_from_yaml(t, f"{where}: transforms[{k}]") for k, t in enumerate(ts)]
    if len(got) == 1:
        return _check_frames(got[0], parent, child, where)
    for g in got:
        if (parent is None or g.parent == parent) and (child is None or g.child == child) and (parent or child):
            return g
    raise ConfigError(
        f"{where}: {len(got)} transforms ({', '.join(f'{g.parent} -> {g.child}' for g in got)}); "
        "name the one to use by its frames (the base and camera frame names)"
    )


def parse_transform(
    text: str, where: str = "transform", parent: Optional[str] = None, child: Optional[str] = None
) -> CellTransform:
    """A transform from the text of one of the formats above (see the module's doc)."""
    if not isinstance(text, str):
        raise TypeError(f"{where}: expected the text of a transform (a str), got {type(text).__name__}")
    s = text.strip()
    if not s:
        raise ConfigError(f"{where}: empty")
    if s.startswith("["):
        try:
            values = json.loads(s)
        except json.JSONDecodeError as e:
            raise ConfigError(f"{where}: not a JSON list of 16 numbers: {e}") from None
        return CellTransform(_checked_matrix(values, where), None, None, "matrix")
    if ":" in s:  # YAML
        doc = parse_yaml_subset(s, where)
        if isinstance(doc, dict) and "transforms" in doc:
            return _from_tf_message(doc, parent, child, where)
        return _check_frames(_from_yaml(doc, where), parent, child, where)
    tokens = s.replace(",", " ").split()
    if any(t.startswith("--") for t in tokens):  # static_transform_publisher flags
        flags, i = {}, 0
        while i < len(tokens):
            if not tokens[i].startswith("--") or i + 1 >= len(tokens):
                raise ConfigError(f"{where}: expected '--name value' pairs, got {tokens[i]!r}")
            flags[tokens[i][2:]] = tokens[i + 1]
            i += 2
        known = {"x", "y", "z", "qx", "qy", "qz", "qw", "roll", "pitch", "yaw", "frame-id", "child-frame-id"}
        unknown = sorted(set(flags) - known)
        if unknown:
            raise ConfigError(
                f"{where}: unknown option --{unknown[0]} (static_transform_publisher's are "
                f"{', '.join('--' + k for k in sorted(known))})"
            )
        try:
            t = [float(flags.get(k, 0.0)) for k in ("x", "y", "z")]
            if any(k in flags for k in ("roll", "pitch", "yaw")):
                if any(k in flags for k in ("qx", "qy", "qz", "qw")):
                    raise ConfigError(f"{where}: give the rotation as --qx..--qw or as --roll --pitch --yaw, not both")
                q = _rpy_quaternion(*(float(flags.get(k, 0.0)) for k in ("roll", "pitch", "yaw")))
            else:
                q = [float(flags.get(k, 1.0 if k == "qw" else 0.0)) for k in ("qx", "qy", "qz", "qw")]
        except ValueError as e:
            raise ConfigError(f"{where}: {e}") from None
        got = CellTransform(
            _pose(t, q, where), flags.get("frame-id"), flags.get("child-frame-id"), "static_transform_publisher"
        )
        return _check_frames(got, parent, child, where)
    lead = 0
    while lead < len(tokens) and _is_number(tokens[lead]):
        lead += 1
    numbers, names = [float(t) for t in tokens[:lead]], tokens[lead:]
    if any(_is_number(t) for t in names):
        names = ["?"]  # numbers after a name: none of the forms
    if len(numbers) == 16 and not names:
        return _check_frames(CellTransform(_checked_matrix(numbers, where)), parent, child, where)
    if len(numbers) == 7 and len(names) in (0, 2):
        got = CellTransform(
            _pose(numbers[:3], numbers[3:], where), *(names or [None, None]), "static_transform_publisher"
        )
        return _check_frames(got, parent, child, where)
    if len(numbers) == 6 and len(names) in (0, 2):
        # the old positional form: x y z yaw pitch roll
        q = _rpy_quaternion(numbers[5], numbers[4], numbers[3])
        got = CellTransform(_pose(numbers[:3], q, where), *(names or [None, None]), "static_transform_publisher")
        return _check_frames(got, parent, child, where)
    raise ConfigError(
        f"{where}: expected 16 numbers (a 4x4 matrix, row-major), 'x y z qx qy qz qw [frame child]', "
        f"'x y z yaw pitch roll [frame child]', static_transform_publisher's --flags or a YAML "
        f"calibration; got {len(numbers)} numbers and {len(names)} words"
    )


def _is_number(t: str) -> bool:
    try:
        float(t)
        return True
    except ValueError:
        return False


def _rpy_quaternion(roll: float, pitch: float, yaw: float) -> list:
    """(x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll), as tf2 composes them."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return [
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    ]


def _check_frames(t: CellTransform, parent: Optional[str], child: Optional[str], where: str) -> CellTransform:
    if parent is not None and t.parent is not None and t.parent != parent:
        hint = " (the file holds the inverse)" if t.child == parent else ""
        raise ConfigError(f"{where}: the transform is from frame '{t.parent}', expected '{parent}'{hint}")
    if child is not None and t.child is not None and t.child != child:
        raise ConfigError(f"{where}: the transform is to frame '{t.child}', expected '{child}'")
    return t


def _read_bounded(path: Path) -> str:
    from ._files import read_bounded

    data = read_bounded(path, "transform file", _MAX_BYTES, ConfigError)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from None


def read_transform(path: PathLike, parent: Optional[str] = None, child: Optional[str] = None) -> CellTransform:
    """T_parent_child from a cell's file (easy_handeye2 .calib, TransformStamped / TFMessage YAML,
    static_transform_publisher arguments, a 4x4 matrix as text or JSON). `parent` / `child`: the
    frame names expected (checked when the file names its frames; a TFMessage of several transforms
    is searched for them)."""
    p = Path(path)
    return parse_transform(_read_bounded(p), str(p), parent, child)


def write_easy_handeye_calib(
    path: PathLike,
    T_base_camera,
    robot_base_frame: str = "base_link",
    tracking_base_frame: str = "camera_link",
    name: str = "graspxfer",
    robot_effector_frame: str = "tool0",
    tracking_marker_frame: str = "marker",
) -> None:
    """Writes an eye-on-base calibration as easy_handeye2 stores it (YAML, atomically)."""
    from ._files import write_atomically

    T = _checked_matrix(T_base_camera, "T_base_camera")
    q = [float(v) for v in matrix_to_quaternion(T[:3, :3])]
    t = [float(v) for v in T[:3, 3]]
    text = (
        f"parameters:\n  name: {name}\n  calibration_type: eye_on_base\n"
        f"  robot_base_frame: {robot_base_frame}\n  robot_effector_frame: {robot_effector_frame}\n"
        f"  tracking_base_frame: {tracking_base_frame}\n  tracking_marker_frame: {tracking_marker_frame}\n"
        f"  freehand_robot_movement: false\n  move_group_namespace: /\n  move_group: manipulator\n"
        f"transform:\n  translation:\n    x: {t[0]!r}\n    y: {t[1]!r}\n    z: {t[2]!r}\n"
        f"  rotation:\n    x: {q[0]!r}\n    y: {q[1]!r}\n    z: {q[2]!r}\n    w: {q[3]!r}\n"
    )
    write_atomically(path, text)


from ._cell_moveit import MESSAGES, check_message, to_moveit  # noqa: E402, F401 (moved; re-exported)
