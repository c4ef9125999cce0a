"""graspxfer plan: read a scene (cloud, depth image, ROS 2 bag) or one object, plan a grasp and
write the plan as JSON (and a picture). Split from cli.py."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Optional

import numpy as np

from ._cli_common import (
    CliError,
    _database,
    _matrix,
    _object_input,
    _positive,
    _robot,
    _sets_key,
    _write_out,
    add_config_args,
    add_gripper_args,
    add_mesh_args,
    add_robot_args,
    add_subcommand,
    apply_gripper_args,
)


def add_parser(sub) -> None:
    """Adds ``graspxfer plan`` to `sub`: its input, planning and output arguments, the arm and the gripper."""
    pl = add_subcommand(
        sub,
        "plan",
        run,
        help="plan a grasp on a scene (cloud or depth image) or one object and write the plan as JSON",
        description="Plan a grasp. Input: --scene CLOUD, --depth IMAGE [--intrinsics K] [--rgb C], or one object "
        "(--object with --scene CLOUD or --mesh MESH). Example, the 6-DOF GraspNet frame with the "
        "built-in templates: graspxfer plan --depth graspnet6dof_blue_mug.npy --templates builtin "
        "--T-base-camera table --picture plan.png --out plan.json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _add_input_args(pl)
    _add_planning_args(pl)
    _add_output_args(pl)
    add_robot_args(pl)
    add_gripper_args(pl)


def _add_input_args(pl) -> None:
    """Add plan's input arguments: the scene, depth image or bag, and one object's mesh."""
    pl.add_argument("--scene", help="scene cloud (.pcd/.ply), camera frame (with --object: one segmented object)")
    pl.add_argument(
        "--depth",
        help="depth image: 16-bit PNG (millimetres unless --depth-scale), .npy/.npz (metres "
        "for floats), or a .npy/.npz frame holding depth, K and image (6-DOF GraspNet)",
    )
    pl.add_argument(
        "--intrinsics",
        help="camera intrinsics for --depth: .json/.yaml with fx, fy, cx, cy or a 3x3 K "
        "(camera_matrix, ROS camera_info), or .npy/.txt K (not needed when the "
        "depth file holds K)",
    )
    pl.add_argument("--rgb", help="colour image aligned to --depth (.png, .jpg, .npy)")
    pl.add_argument(
        "--bag",
        help="a ROS 2 bag (folder or file; sqlite3 or MCAP; needs graspxfer[ros]): the scene "
        "from --cloud-topic, or from --depth-topic with --info-topic (and --rgb-topic)",
    )
    pl.add_argument("--cloud-topic", help="--bag: the sensor_msgs/PointCloud2 topic (default: the bag's only one)")
    pl.add_argument("--depth-topic", help="--bag: the depth sensor_msgs/Image topic (16UC1 mm or 32FC1 m)")
    pl.add_argument("--info-topic", help="--bag: the sensor_msgs/CameraInfo topic of the depth image")
    pl.add_argument("--rgb-topic", help="--bag: a colour sensor_msgs/Image registered to the depth image")
    pl.add_argument(
        "--stamp",
        help="--bag: the message nearest to this time (seconds or nanoseconds since the epoch; default: the first)",
    )
    pl.add_argument(
        "--depth-scale",
        type=_positive,
        default=None,
        metavar="M",
        help="metres per depth unit (default: the intrinsics file's depth_scale, else 0.001 for "
        "integer images, 1 for float images)",
    )
    add_mesh_args(pl, "one object (with --object)")


def _add_planning_args(pl) -> None:
    """Add plan's planning arguments: templates, config, camera pose, background, region of interest, --object."""
    pl.add_argument(
        "--templates",
        required=True,
        help="template database folder, or 'builtin' for the demo templates ("
        + ", ".join(("cup", "wrench", "pliers", "cable_adapter", "toy_manipulator", "toy_humanoid"))
        + ")",
    )
    add_config_args(
        pl,
        "planner config (.json/.yaml; every field: examples/cell.yaml)",
        "camera pose in the robot base frame: 16 numbers row-major, "
        "'x y z qx qy qz qw', or a file: .json/.txt matrix, an easy_handeye2 "
        ".calib, a TransformStamped/TFMessage .yaml (graspxfer.cell); 'table': a "
        "trial pose with the robot base on the scene's table plane (no "
        "calibration needed, not a calibration)",
    )
    pl.add_argument(
        "--calib-frames",
        nargs=2,
        metavar=("BASE", "CAMERA"),
        help="the frame names the --T-base-camera file must name (when it names frames): the robot "
        "base frame and the camera frame",
    )
    pl.add_argument("--background", help="empty-workspace snapshot for background subtraction")
    pl.add_argument(
        "--roi",
        type=float,
        nargs=6,
        metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
        help="region of interest: segment only the points inside this axis-aligned box (metres, in "
        "--roi-frame); sets segmentation.crop and roi of the config, and removes only the "
        "support plane inside it (segmentation.max_planes 1)",
    )
    pl.add_argument(
        "--roi-frame",
        choices=["base", "camera"],
        default="base",
        help="frame of --roi: the robot base (default; placed by the camera pose) or the camera",
    )
    pl.add_argument("--object", action="store_true", help="the input is one segmented object (--scene or --mesh)")


def _add_output_args(pl) -> None:
    """Add plan's output arguments: the plan JSON (or MoveIt fields), the picture and the rerun recording."""
    pl.add_argument("--out", help="write the plan JSON here (default: stdout); keys: docs/plan_json.md")
    pl.add_argument(
        "--format",
        choices=["plan", "moveit"],
        default="plan",
        help="plan: graspxfer's plan JSON; moveit: moveit_msgs/Grasp and vision_msgs/Detection3D "
        "fields as JSON (docs/cell.md)",
    )
    pl.add_argument("--base-frame", default="base_link", help="--format moveit: the robot base frame's name")
    pl.add_argument(
        "--flange-frame",
        default="tool0",
        help="--format moveit: the name of the link the gripper is mounted on (MoveIt's grasp pose is its pose)",
    )
    pl.add_argument(
        "--finger-joints",
        nargs="+",
        default=["finger_joint"],
        help="--format moveit: the gripper's finger joint names (each at half the opening)",
    )
    pl.add_argument(
        "--picture",
        help="write a PNG of the plan: every cluster with its category and why it "
        "failed, the chosen grasp when there is one",
    )
    pl.add_argument(
        "--camera-frame",
        action="store_true",
        help="draw the picture in the camera frame (default: the robot base frame, z up)",
    )
    pl.add_argument(
        "--rerun",
        metavar="FILE.rrd",
        help="write the plan as a rerun recording (3-D: the scene, clusters by category, models, every "
        "candidate grasp by score, the gripper at the chosen grasp, the flange); needs "
        "pip install 'graspxfer[viz]'; --camera-frame applies",
    )


def run(args) -> int:
    from . import io

    cloud, normals, what, colors = _plan_input(args)
    planner = _planner(args, cloud if not args.object else None)
    if args.object:
        finite = np.isfinite(cloud).all(axis=1)
        if not finite.all():
            cloud = np.ascontiguousarray(cloud[finite])
            normals = None if normals is None else np.ascontiguousarray(normals[finite])
        plan = planner.plan(cloud, normals)
    else:
        background = io.read_cloud(args.background) if args.background else None
        plan = planner.plan_scene(cloud, background, colors)
    if args.format == "moveit":
        from . import cell

        text = json.dumps(
            cell.to_moveit(
                plan,
                planner.config,
                base_frame=args.base_frame,
                flange_frame=args.flange_frame,
                finger_joints=tuple(args.finger_joints),
            ),
            indent=2,
        )
    else:
        text = plan.to_json()
    ok = plan.ok()
    if args.out:
        _write_out(args.out, text + "\n", "the plan")
    else:
        print(text)
    if args.picture:
        from . import report

        T_plot = None if args.camera_frame else np.asarray(planner.config.T_base_camera)
        report.plot_plan(
            args.picture,
            plan,
            scene_cloud=None if args.object else cloud,
            object_cloud=cloud if args.object else None,
            T_plot_camera=T_plot,
        )
        print(
            f"graspxfer plan: picture ({'camera' if args.camera_frame else 'robot base'} frame): {args.picture}",
            file=sys.stderr,
        )
    if args.rerun:
        from . import report

        report.write_rerun(
            args.rerun,
            plan,
            scene_cloud=None if args.object else cloud,
            object_cloud=cloud if args.object else None,
            config=planner.config,
            frame="camera" if args.camera_frame else "base",
        )
        print(
            f"graspxfer plan: rerun recording ({'camera' if args.camera_frame else 'robot base'} frame): {args.rerun}",
            file=sys.stderr,
        )
    print(f"graspxfer plan: {plan.status}: {plan.message}", file=sys.stderr)
    return 0 if ok else 1


def _plan_input(args):
    """(cloud (N, 3) camera frame, NaN rows allowed, normals or None, what, colours (N, 3) or None) of
    graspxfer plan."""
    from . import io

    given = [n for n in ("scene", "depth", "mesh", "bag") if getattr(args, n, None)]
    if len(given) != 1:
        raise CliError(
            "give the input as one of --scene (a cloud file), --depth (a depth image), --bag (a ROS 2 "
            f"bag) or --mesh (an object mesh, with --object); got {', '.join('--' + g for g in given) or 'none'}"
        )
    for flag in ("cloud_topic", "depth_topic", "info_topic", "rgb_topic", "stamp"):
        if getattr(args, flag, None) is not None and not args.bag:
            raise CliError(f"--{flag.replace('_', '-')} goes with --bag")
    if args.bag:
        return _bag_input(args)
    if args.mesh and not args.object:
        raise CliError("--mesh is one object: add --object (a scene comes as --scene or --depth)")
    for flag in ("intrinsics", "rgb", "depth_scale"):
        if getattr(args, flag) is not None and not args.depth and not (flag == "depth_scale" and args.bag):
            raise CliError(f"--{flag.replace('_', '-')} goes with --depth")
    if args.depth:
        data = io.read_depth_cloud(args.depth, args.intrinsics, args.rgb, args.depth_scale)
        return _depth_input(data, args.depth, args.depth)
    if args.object:
        pts, nrm, what = _object_input(args)
        return pts, nrm, what, None
    data = io.read_cloud_data(args.scene)
    colors = np.asarray(data.colors) if data.colors.shape[0] == data.points.shape[0] else None
    return np.ascontiguousarray(data.points), None, args.scene, colors


def _bag_input(args):
    """graspxfer plan's input from a ROS 2 bag: a PointCloud2 topic, or a depth Image with its
    CameraInfo (and a colour Image)."""
    from . import bags, io

    for flag in ("intrinsics", "rgb"):
        if getattr(args, flag) is not None:
            raise CliError(f"--{flag} goes with --depth; a bag carries its camera info (--info-topic)")
    stamp = None
    if args.stamp is not None:
        try:
            v = float(args.stamp)
        except ValueError:
            raise CliError(f"--stamp: expected seconds or nanoseconds since the epoch, got {args.stamp!r}") from None
        stamp = int(v) if v > 1e12 else int(round(v * 1e9))
    if args.object:
        raise CliError("--bag is a scene (segmented by the planner); --object takes --scene or --mesh")
    cloud_topic, depth_topic = args.cloud_topic, args.depth_topic
    if not cloud_topic and not depth_topic:
        kinds = bags.topics(args.bag)
        clouds = [t for t, k in kinds.items() if k == "sensor_msgs/msg/PointCloud2"]
        if len(clouds) == 1:
            cloud_topic = clouds[0]
        else:
            raise CliError(
                f"{args.bag}: name the input: --cloud-topic, or --depth-topic with --info-topic "
                f"(topics: {', '.join(f'{t} ({k})' for t, k in kinds.items()) or 'none'})"
            )
    if cloud_topic:
        if depth_topic or args.info_topic or args.rgb_topic:
            raise CliError("--cloud-topic or --depth-topic/--info-topic/--rgb-topic, not both")
        c = bags.read_cloud(args.bag, cloud_topic, stamp)
        print(
            f"graspxfer plan: {args.bag}: {cloud_topic}: {c.width} x {c.height} points, frame {c.frame_id!r}",
            file=sys.stderr,
        )
        return np.ascontiguousarray(c.points), None, args.bag, c.colors
    if not args.info_topic:
        raise CliError("--depth-topic needs --info-topic (the sensor_msgs/CameraInfo of the depth image)")
    f = bags.read_depth(args.bag, depth_topic, args.info_topic, args.rgb_topic, stamp, args.depth_scale)
    data = io.cloud_from_depth(f.depth, f.K, 1.0, f.rgb)
    return _depth_input(data, args.bag, f"{args.bag}: {depth_topic}", f", frame {f.frame_id!r}")


def _depth_input(data, source: str, where: str, note: str = ""):
    """graspxfer plan's input from the organised cloud of a depth image (`data`, an io.CloudData):
    (points, None, `source`, colours or None), after one line on stderr naming `where` the image came
    from (with `note` at its end). Raises CliError when no pixel has a valid depth."""
    pts = np.asarray(data.points)
    valid = int(np.isfinite(pts).all(axis=1).sum())
    print(
        f"graspxfer plan: {where}: {data.width} x {data.height} depth image, {valid} pixels with depth{note}",
        file=sys.stderr,
    )
    if valid == 0:
        raise CliError(f"{where}: no pixel has a valid depth (check --depth-scale)")
    colors = np.asarray(data.colors) if data.colors.shape[0] == pts.shape[0] else None
    return np.ascontiguousarray(pts), None, source, colors


def _planner(args, scene: Optional[np.ndarray] = None):
    from . import Planner, PlannerConfig

    config = PlannerConfig.load(args.config) if args.config else PlannerConfig()
    apply_gripper_args(args, config)
    if args.T_base_camera == "table":
        if scene is None:
            raise CliError("--T-base-camera table needs a scene (--scene or --depth) with a table in it")
        T, plane = table_camera_pose(scene)
        config.T_base_camera = T
        if config.table_plane is None:
            config.table_plane = plane
        print(
            "graspxfer plan: --T-base-camera table: the robot base placed on the scene's table plane "
            "(a trial pose, not a calibration): " + " ".join(f"{v:.4g}" for v in T.reshape(-1)),
            file=sys.stderr,
        )
    else:
        frames = getattr(args, "calib_frames", None) or (None, None)
        T = _matrix(args.T_base_camera, "--T-base-camera", *frames)
        if T is not None:
            config.T_base_camera = T
        elif not (args.config and _sets_key(args.config, "T_base_camera")):
            # An identity camera pose would send the robot to grasps in the camera's frame.
            raise CliError(
                "no camera pose: give --T-base-camera (16 numbers, row-major, or a file holding them; "
                "'table' for a trial pose on the scene's table plane) or set T_base_camera in the "
                "--config file"
            )
    if getattr(args, "roi", None) is not None:
        seg = config.segmentation
        seg.roi, seg.roi_frame = _roi(args.roi, args.roi_frame)
        seg.crop = True
        # A workspace box holds the support, not the floor and walls a whole view may show: the
        # further planes of max_planes would find the flattest side of an object instead.
        seg.max_planes = min(seg.max_planes, 1)
        config.segmentation = seg
    return Planner(_database(args.templates), _robot(args), config)


def _roi(values: Optional[list], frame: str):
    """The workspace box of --roi XMIN YMIN ZMIN XMAX YMAX ZMAX (metres, axis-aligned in `frame`)."""
    from .perception import Frame, OrientedBox

    lo, hi = np.asarray(values[:3], dtype=float), np.asarray(values[3:], dtype=float)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise CliError(f"--roi: every bound must be a finite number of metres, got {values}")
    if (hi <= lo).any():
        axis = "xyz"[int(np.argmax(hi <= lo))]
        raise CliError(f"--roi: expected XMIN YMIN ZMIN XMAX YMAX ZMAX with each max above its min; {axis} is not")
    box = OrientedBox(center=(lo + hi) / 2, extents=hi - lo)
    return box, Frame.Base if frame == "base" else Frame.Camera


def table_camera_pose(cloud: np.ndarray, distance: float = 0.01, base_offset: float = 0.45):
    """(T_base_camera, table_plane) from the dominant plane of a camera-frame scene, for trying
    the planner before a hand-eye calibration exists: the base frame lies on that plane (z up,
    towards the camera), its origin base_offset metres from where the optical axis meets the
    plane (or the camera's foot on it), towards the camera; x points away from the camera.
    Raises CliError when the scene has no plane."""
    from . import perception

    pts = np.ascontiguousarray(cloud[np.isfinite(cloud).all(axis=1)])
    if len(pts) < 100:
        raise CliError("--T-base-camera table: the scene has fewer than 100 points")
    if len(pts) > 60000:
        pts = np.ascontiguousarray(pts[np.random.default_rng(0).choice(len(pts), 60000, replace=False)])
    res = perception.remove_plane(pts, distance)
    coeffs = np.asarray(res.coefficients, float)
    if not res.found or not np.any(coeffs[:3]):
        raise CliError("--T-base-camera table: found no table plane in the scene; give --T-base-camera")
    n, d = coeffs[:3] / np.linalg.norm(coeffs[:3]), coeffs[3] / np.linalg.norm(coeffs[:3])
    if d < 0:  # n towards the camera (the origin): n . 0 + d > 0
        n, d = -n, -d
    axis = np.array([0.0, 0.0, 1.0])
    denom = n @ axis
    hit = -d / denom * axis if denom < -1e-6 else -d * n  # optical axis meets the plane, else the foot
    x = axis - (axis @ n) * n
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-6 else np.cross(n, [1.0, 0, 0])
    x /= np.linalg.norm(x)
    T_camera_base = np.eye(4)
    T_camera_base[:3, :3] = np.column_stack([x, np.cross(n, x), n])
    T_camera_base[:3, 3] = hit - base_offset * x
    return np.linalg.inv(T_camera_base), np.r_[n, d]
