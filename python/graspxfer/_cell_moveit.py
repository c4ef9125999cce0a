"""MoveIt-shaped output of graspxfer.cell (re-exported there): the ROS 2 message definitions it
follows, check_message and to_moveit."""

from __future__ import annotations

from typing import Any

import numpy as np

from .cell import matrix_to_quaternion

# ---------------------------------------------------------------------------- MoveIt-shaped output

# The ROS 2 message definitions the output follows (moveit_msgs, trajectory_msgs, geometry_msgs,
# std_msgs, builtin_interfaces, vision_msgs 4): field name -> type; "T[]" a list of T. The test
# checks every field of the output against them.
MESSAGES = {
    "builtin_interfaces/Time": {"sec": "int32", "nanosec": "uint32"},
    "builtin_interfaces/Duration": {"sec": "int32", "nanosec": "uint32"},
    "std_msgs/Header": {"stamp": "builtin_interfaces/Time", "frame_id": "string"},
    "geometry_msgs/Point": {"x": "float64", "y": "float64", "z": "float64"},
    "geometry_msgs/Vector3": {"x": "float64", "y": "float64", "z": "float64"},
    "geometry_msgs/Quaternion": {"x": "float64", "y": "float64", "z": "float64", "w": "float64"},
    "geometry_msgs/Pose": {"position": "geometry_msgs/Point", "orientation": "geometry_msgs/Quaternion"},
    "geometry_msgs/PoseStamped": {"header": "std_msgs/Header", "pose": "geometry_msgs/Pose"},
    "geometry_msgs/Vector3Stamped": {"header": "std_msgs/Header", "vector": "geometry_msgs/Vector3"},
    "geometry_msgs/PoseWithCovariance": {"pose": "geometry_msgs/Pose", "covariance": "float64[36]"},
    "trajectory_msgs/JointTrajectoryPoint": {
        "positions": "float64[]",
        "velocities": "float64[]",
        "accelerations": "float64[]",
        "effort": "float64[]",
        "time_from_start": "builtin_interfaces/Duration",
    },
    "trajectory_msgs/JointTrajectory": {
        "header": "std_msgs/Header",
        "joint_names": "string[]",
        "points": "trajectory_msgs/JointTrajectoryPoint[]",
    },
    "moveit_msgs/GripperTranslation": {
        "direction": "geometry_msgs/Vector3Stamped",
        "desired_distance": "float32",
        "min_distance": "float32",
    },
    "moveit_msgs/Grasp": {
        "id": "string",
        "pre_grasp_posture": "trajectory_msgs/JointTrajectory",
        "grasp_posture": "trajectory_msgs/JointTrajectory",
        "grasp_pose": "geometry_msgs/PoseStamped",
        "grasp_quality": "float64",
        "pre_grasp_approach": "moveit_msgs/GripperTranslation",
        "post_grasp_retreat": "moveit_msgs/GripperTranslation",
        "post_place_retreat": "moveit_msgs/GripperTranslation",
        "max_contact_force": "float32",
        "allowed_touch_objects": "string[]",
    },
    "vision_msgs/ObjectHypothesis": {"class_id": "string", "score": "float64"},
    "vision_msgs/ObjectHypothesisWithPose": {
        "hypothesis": "vision_msgs/ObjectHypothesis",
        "pose": "geometry_msgs/PoseWithCovariance",
    },
    "vision_msgs/BoundingBox3D": {"center": "geometry_msgs/Pose", "size": "geometry_msgs/Vector3"},
    "vision_msgs/Detection3D": {
        "header": "std_msgs/Header",
        "results": "vision_msgs/ObjectHypothesisWithPose[]",
        "bbox": "vision_msgs/BoundingBox3D",
        "id": "string",
    },
}


def check_message(value: Any, type_name: str, where: str = "msg") -> None:
    """Raises ValueError naming the field when `value` is not a `type_name` (MESSAGES) as plain data."""
    if type_name.endswith("]"):
        base, count = type_name[:-1].split("[")
        if not isinstance(value, list):
            raise ValueError(f"{where}: expected a list of {base}, got {type(value).__name__}")
        if count and len(value) != int(count):
            raise ValueError(f"{where}: expected {count} items, got {len(value)}")
        for i, v in enumerate(value):
            check_message(v, base, f"{where}[{i}]")
        return
    if type_name in MESSAGES:
        fields = MESSAGES[type_name]
        if not isinstance(value, dict):
            raise ValueError(f"{where}: expected a {type_name} (a mapping), got {type(value).__name__}")
        if set(value) != set(fields):
            raise ValueError(
                f"{where}: {type_name} fields differ: missing {sorted(set(fields) - set(value))}, "
                f"extra {sorted(set(value) - set(fields))}"
            )
        for k, t in fields.items():
            check_message(value[k], t, f"{where}.{k}")
        return
    if type_name == "string":
        ok = isinstance(value, str)
    elif type_name.startswith("float"):
        ok = isinstance(value, float) and np.isfinite(value)
    elif type_name in ("int32", "uint32"):
        ok = isinstance(value, int) and not isinstance(value, bool) and (value >= 0 or type_name == "int32")
    else:
        raise ValueError(f"{where}: unknown type {type_name}")
    if not ok:
        raise ValueError(f"{where}: expected {type_name}, got {value!r}")


def _header(frame: str) -> dict:
    return {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame}


def _pose_msg(T: np.ndarray) -> dict:
    q = matrix_to_quaternion(T[:3, :3])
    return {
        "position": dict(zip("xyz", (float(v) for v in T[:3, 3]))),
        "orientation": dict(zip("xyzw", (float(v) for v in q))),
    }


def _posture(joints: tuple, position: float, frame: str) -> dict:
    return {
        "header": _header(frame),
        "joint_names": list(joints),
        "points": [
            {
                "positions": [float(position)] * len(joints),
                "velocities": [],
                "accelerations": [],
                "effort": [],
                "time_from_start": {"sec": 1, "nanosec": 0},
            }
        ],
    }


def _translation(direction, frame: str, desired: float, minimum: float) -> dict:
    d = np.asarray(direction, float)
    d = d / max(float(np.linalg.norm(d)), 1e-12)
    return {
        "direction": {"header": _header(frame), "vector": dict(zip("xyz", (float(v) for v in d)))},
        "desired_distance": float(desired),
        "min_distance": float(minimum),
    }


def _object_box(points: np.ndarray) -> tuple:
    """Centre pose (principal axes, right-handed) and size of an object's points."""
    c = points.mean(axis=0)
    _, _, Vt = np.linalg.svd(points - c, full_matrices=False)
    R = Vt.T
    if np.linalg.det(R) < 0:
        R[:, 2] = -R[:, 2]
    local = (points - c) @ R
    lo, hi = local.min(axis=0), local.max(axis=0)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = c + R @ ((lo + hi) / 2)
    return T, hi - lo


def to_moveit(
    plan,
    config=None,
    *,
    base_frame: str = "base_link",
    flange_frame: str = "tool0",
    finger_joints: tuple = ("finger_joint",),
    finger_position: str = "half_opening",
    max_grasps: int = 10,
    lift: float = 0.1,
) -> dict:
    """A plan (GraspPlan, or a ScenePlan: every object) as MoveIt would take it: ``grasps``, a list
    of ``moveit_msgs/Grasp`` (plain dicts with the message's field names; the chosen grasp first,
    then the other valid candidates by rank score, at most `max_grasps` per object) and
    ``detections``, one ``vision_msgs/Detection3D`` per object.

    The mapping (docs/cell.md): ``grasp_pose`` is T_base_flange (MoveIt's grasp pose is the pose of
    the end effector's parent link) in `base_frame`; the chosen grasp's is the planner's reachable,
    collision-checked one, the other candidates' are their refined poses through
    PlannerConfig.T_flange_grasp, not searched for an orientation. ``pre_grasp_approach``: the
    gripper's +z (graspxfer's approach axis) in `flange_frame`, ``orientation_search.approach_distance``
    desired and half of it minimum; ``post_grasp_retreat``: up (+z of `base_frame`) by `lift`.
    ``pre_grasp_posture`` / ``grasp_posture``: each of `finger_joints` at half the gripper's maximum
    opening / half the grasp's width (``finger_position="half_opening"``, a prismatic finger per
    side) or at the whole width (``"opening"``). ``grasp_quality``: the rank score.
    ``max_contact_force`` 0 (not limited: the gripper model has no force). Detections: ``class_id``
    the category ("unknown" too), ``score`` 1 - unexplained / (2 x unknown_threshold) clipped to
    [0, 1] (0.5 at the threshold), the box of the completed model's points along their principal
    axes, in `base_frame` (size 0 when the plan has no model). ``trajectory``: the chosen plan's pick
    path (pre-grasp, approach, grasp, lift; GraspPlan.trajectory) as a ``trajectory_msgs/JointTrajectory``
    without timing, or None (``trajectory_grasp_index``: its point at the grasp). `config`: the PlannerConfig the plan was made with (for the gripper, the
    approach and the frames of plans that have no chosen grasp)."""
    from . import PlannerConfig

    cfg = config if config is not None else PlannerConfig()
    plans = list(plan.objects) if hasattr(plan, "objects") else [plan]
    chosen_object = plan.chosen_object if hasattr(plan, "objects") else (0 if plan.ok() else -1)
    T_base_camera = np.asarray(cfg.T_base_camera, float)
    T_flange_grasp = np.asarray(cfg.T_flange_grasp, float)
    T_grasp_flange = np.linalg.inv(T_flange_grasp)
    if finger_position not in ("half_opening", "opening"):
        raise ValueError(f"finger_position: 'half_opening' or 'opening', got {finger_position!r}")
    half = finger_position == "half_opening"
    opening = float(cfg.gripper.max_opening)
    approach = float(cfg.orientation_search.approach_distance)
    approach_dir = T_flange_grasp[:3, 2]  # the grasp frame's z in the flange frame
    grasps, detections = [], []
    order = ([chosen_object] if chosen_object >= 0 else []) + [k for k in range(len(plans)) if k != chosen_object]
    for k in order:
        p = plans[k]
        cands = []
        if p.ok():
            cands.append(
                (
                    f"object{k}/{p.grasp.name}",
                    np.asarray(p.T_base_flange, float),
                    float(p.grasp.width),
                    float(p.candidates[p.chosen].rank_score) if p.chosen >= 0 else 0.0,
                )
            )
        others = sorted(
            (c for i, c in enumerate(p.candidates) if c.rank_score >= 0 and i != p.chosen), key=lambda c: -c.rank_score
        )
        for c in others:
            T = T_base_camera @ np.asarray(c.grasp.pose, float) @ T_grasp_flange
            cands.append((f"object{k}/{c.grasp.name}", T, float(c.grasp.width), float(c.rank_score)))
        for name, T, width, score in cands[:max_grasps]:
            g = {
                "id": name,
                "pre_grasp_posture": _posture(finger_joints, opening / 2 if half else opening, flange_frame),
                "grasp_posture": _posture(finger_joints, width / 2 if half else width, flange_frame),
                "grasp_pose": {"header": _header(base_frame), "pose": _pose_msg(T)},
                "grasp_quality": score,
                "pre_grasp_approach": _translation(approach_dir, flange_frame, approach, approach / 2),
                "post_grasp_retreat": _translation([0, 0, 1], base_frame, lift, lift / 2),
                "post_place_retreat": _translation(-approach_dir, flange_frame, approach, approach / 2),
                "max_contact_force": 0.0,  # the gripper model has no force; 0: not limited
                "allowed_touch_objects": [f"object{k}"],
            }
            grasps.append(g)
        pts = np.asarray(p.completion.points, float).reshape(-1, 3)
        if len(pts) >= 3:
            T_box, size = _object_box(pts @ T_base_camera[:3, :3].T + T_base_camera[:3, 3])
        else:
            T_box, size = np.eye(4), np.zeros(3)
        thr = float(cfg.recognition.unknown_threshold)
        unexplained = float(p.recognition.normalized_score) if np.isfinite(p.recognition.normalized_score) else 1e9
        score = float(np.clip(1.0 - unexplained / (2.0 * thr), 0.0, 1.0))
        pose = {"pose": _pose_msg(T_box), "covariance": [0.0] * 36}
        detections.append(
            {
                "header": _header(base_frame),
                "results": [{"hypothesis": {"class_id": str(p.category), "score": score}, "pose": pose}],
                "bbox": {"center": _pose_msg(T_box), "size": dict(zip("xyz", (float(v) for v in size)))},
                "id": f"object{k}",
            }
        )
    out = {
        "format": "graspxfer-moveit",
        "base_frame": base_frame,
        "flange_frame": flange_frame,
        "grasps": grasps,
        "detections": detections,
        "trajectory": None,
        "trajectory_grasp_index": -1,
    }
    if chosen_object >= 0 and not plans[chosen_object].trajectory.empty:
        out["trajectory"] = _joint_trajectory(plans[chosen_object].trajectory, base_frame)
        out["trajectory_grasp_index"] = int(plans[chosen_object].trajectory.grasp_index)
    return out


def _joint_trajectory(t, base_frame: str) -> dict:
    """An ArmTrajectory as a ``trajectory_msgs/JointTrajectory`` (no timing: time_from_start 0;
    time-parameterise it, e.g. with MoveIt's TOTG, before sending it)."""
    return {
        "header": _header(base_frame),
        "joint_names": list(t.joint_names),
        "points": [
            {
                "positions": [float(v) for v in row],
                "velocities": [],
                "accelerations": [],
                "effort": [],
                "time_from_start": {"sec": 0, "nanosec": 0},
            }
            for row in np.asarray(t.positions)
        ],
    }
