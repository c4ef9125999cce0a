"""The ``graspxfer`` command: demo, teach, plan, eval, simulate, config.

Bad arguments and files exit with status 2 and one line on stderr, never a traceback.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Optional

import numpy as np


class CliError(Exception):
    """A user-facing error: printed as one line."""


def _progress(done: int, total: int, label: str) -> None:
    width = 30
    filled = int(width * done / max(1, total))
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label:<16}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _non_negative(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v >= 0.0 and np.isfinite(v)):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def _print_table(headers, rows) -> None:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    for k, r in enumerate(cells):
        print("  ".join(c.rjust(w) if k and c.replace(".", "", 1).replace("%", "").lstrip("-").isdigit() else c.ljust(w)
                        for c, w in zip(r, widths)))
        if k == 0:
            print("  ".join("-" * w for w in widths))


#: The CLI's own small files (poses, grasp lists, category maps, plans, URDFs): larger is no such file.
_MAX_SMALL_FILE = 16 << 20


def _read_small_file(path, what: str) -> bytes:
    """The bytes of one of the CLI's own input files, read once: a regular file (not a FIFO, a
    device or a folder, which would hang or never end) of at most 16 MiB. Raises CliError naming
    the file and what it was for."""
    from ._files import read_bounded

    return read_bounded(path, what, _MAX_SMALL_FILE, CliError)


def _read_small_text(path, what: str) -> str:
    try:
        return _read_small_file(path, what).decode("utf-8")
    except UnicodeDecodeError as e:
        raise CliError(f"{path}: the {what} is not UTF-8 text ({e.reason} at byte {e.start})") from None


def _matrix(text: Optional[str], name: str, parent: Optional[str] = None,
            child: Optional[str] = None) -> Optional[np.ndarray]:
    """A 4x4 pose from 16 numbers (inline, or a .json/.txt file holding them) or from a cell's
    calibration file or transform (graspxfer.cell: an easy_handeye2 .calib, a TransformStamped or
    TFMessage .yaml, static_transform_publisher's 'x y z qx qy qz qw [frame child]'), whose frame
    names are checked against `parent` / `child` when both sides name them."""
    if text is None:
        return None
    from . import ConfigError, cell

    p = Path(text)
    want = f"{name}: expected a 4x4 matrix (16 numbers, or a .json/.txt file holding them)"
    try:
        if p.exists() or p.is_symlink():
            want = f"{name} {p}: expected a 4x4 matrix (16 numbers, row-major; a .json file holds a list of them)"
            raw = _read_small_text(p, f"{name} matrix")
            if p.suffix.lower() in (".calib", ".yaml", ".yml") or (p.suffix != ".json" and ":" in raw):
                return cell.parse_transform(raw, f"{name} {p}", parent, child).matrix
            if p.suffix != ".json" and len(raw.replace(",", " ").split()) != 16:
                return cell.parse_transform(raw, f"{name} {p}", parent, child).matrix
            values = json.loads(raw) if p.suffix == ".json" else [float(v) for v in raw.replace(",", " ").split()]
        else:
            if len(text.replace(",", " ").split()) != 16:
                return cell.parse_transform(text, name, parent, child).matrix
            values = [float(v) for v in text.replace(",", " ").split()]
        T = np.asarray(values, dtype=float).reshape(4, 4)
    except ConfigError as e:
        raise CliError(str(e)) from None
    except (ValueError, TypeError, json.JSONDecodeError) as e:
        raise CliError(f"{want}: {e}") from None
    if not np.isfinite(T).all():
        raise CliError(f"{want}: not all finite (NaN or inf)")
    return T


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


def _robot(args):
    from . import Robot

    if args.robot:
        return Robot.from_urdf(args.robot, args.base, args.tip)
    return Robot.fanuc_lr_mate_200id_7l()


def cmd_demo(args) -> int:
    from . import demo

    out = Path(args.out)
    print(f"graspxfer demo: {args.objects_per_category} objects per category, seed {args.seed}, view {args.view}",
          file=sys.stderr)
    res = demo.run_demo(n_per_category=args.objects_per_category, seed=args.seed, view=args.view,
                        report_dir=out, progress=None if args.quiet else _progress, shape_weight=args.shape_weight,
                        intrinsic_weight=args.intrinsic_weight, physics=args.physics,
                        sim_options=_sim_options(args) if args.physics else None, executor=args.executor,
                        workers=args.workers, ray_address=args.ray_address, threads=args.threads)
    if args.json:
        _write_json(args.json, {"command": "demo", "seed": args.seed, "view": args.view, "accuracy": res.accuracy,
                                "executable_rate": res.executable_rate, "physics_rate": res.physics_rate,
                                "objects": demo.result_records(res)})
    print("\nClassification (rows: true, columns: predicted)")
    _print_table(["true \\ predicted", *res.categories, "unknown"],
                 [[c, *res.confusion[i].tolist()] for i, c in enumerate(res.categories)])
    print(f"\naccuracy {100 * res.accuracy:.2f}%  (paper: 94.17%)   executable grasps {100 * res.executable_rate:.1f}%")
    median_total = float(np.median([r.timings.get("total", 0.0) for r in res.objects])) if res.objects else 0.0
    print("\nTargets")
    _print_table(["measure", "value", "target", "met"], [
        ["classification accuracy", f"{100 * res.accuracy:.1f}%", ">= 99%", "yes" if res.accuracy >= 0.99 else "no"],
        ["objects with an executable grasp", f"{100 * res.executable_rate:.1f}%", ">= 95%",
         "yes" if res.executable_rate >= 0.95 else "no"],
        ["median time per object", f"{1e3 * median_total:.0f} ms", "<= 500 ms", "yes" if median_total <= 0.5 else "no"],
    ])
    print("\nPer category (Table II)")
    _print_table(*demo.category_table(res))
    if res.physics_rate is not None:
        _print_physics_summary(demo, res)
    if res.example is not None:
        print(f"\nTransferred grasps of {res.example['object'].name} (Table I)")
        _print_table(*demo.quality_table(res.example["plan"]))
    print("\nTime per stage")
    _print_table(*demo.timing_table(res))
    print(f"\nreport: {res.report}")
    return 0


def _load_grasps(path: Path):
    from . import Grasp

    try:
        data = json.loads(_read_small_text(path, "grasp file"))
    except json.JSONDecodeError as e:
        raise CliError(f"{path}: cannot read the grasp file: {e}") from None
    items = data["grasps"] if isinstance(data, dict) and "grasps" in data else data
    if not isinstance(items, list) or not items:
        raise CliError(f"{path}: expected a list of grasps (or {{'grasps': [...]}})")
    for k, g in enumerate(items):
        if not isinstance(g, dict):
            raise CliError(f"{path}: grasp {k}: expected an object {{name, pose | joints, width, tags}}, "
                           f"got {type(g).__name__} {json.dumps(g)[:40]}")
    return items, Grasp



def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v > 0.0 and np.isfinite(v)):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def _cloud_with_normals(path: str):
    """(points, normals or None) of a cloud file: the file's normals are used when it has them
    (finite unit vectors, one per point); otherwise the library estimates them."""
    from . import io

    data = io.read_cloud_data(path)
    points = np.ascontiguousarray(data.points)
    normals = np.asarray(data.normals)
    if len(normals) == len(points) and len(points):
        ok = np.isfinite(normals).all(axis=1) & (np.abs(np.linalg.norm(normals, axis=1) - 1.0) < 1e-3)
        if ok.all():
            return points, np.ascontiguousarray(normals)
        if ok.any():
            print(f"graspxfer: {path}: {int((~ok).sum())} of {len(ok)} stored normals are not unit vectors; "
                  "estimating all normals instead", file=sys.stderr)
    return points, None


def _mesh_input(path: str, points: int, seed: int, scale: Optional[float]):
    """(points, outward normals) sampled by area from a mesh file."""
    from . import io

    return io.mesh_cloud(path, points, seed, scale)


def _object_input(args):
    """(points, normals or None, source) of teach/plan --object: --cloud/--scene file or --mesh."""
    mesh = getattr(args, "mesh", None)
    if mesh:
        pts, nrm = _mesh_input(mesh, args.mesh_points, args.seed, args.mesh_scale)
        return pts, nrm, mesh
    path = getattr(args, "cloud", None) or getattr(args, "scene", None)
    if Path(path).suffix.lower() == ".obj":
        raise CliError(f"{path}: a mesh: pass it as --mesh (sampled by area with outward normals)")
    pts, nrm = _cloud_with_normals(path)
    return pts, nrm, path


BUILTIN = "builtin"


def _database(spec: str):
    """A TemplateDatabase from a folder, or the demo templates for 'builtin'."""
    from . import TemplateDatabase

    if spec == BUILTIN:
        from . import demo, sim

        return demo.demo_database([sim.make_template(c) for c in sim.CATEGORIES])
    return TemplateDatabase.load(spec)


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


def cmd_teach(args) -> int:
    from . import TemplateDatabase, teach_template

    if bool(args.cloud) == bool(args.mesh):
        raise CliError("give the object as --cloud (a .pcd/.ply cloud) or --mesh (a .obj/.ply mesh), one of them")
    cloud, normals, _ = _object_input(args)
    items, Grasp = _load_grasps(Path(args.grasps))
    T_base_camera = _matrix(args.T_base_camera, "--T-base-camera")
    robot = _robot(args) if any("joints" in g for g in items) else None
    T_flange_grasp = _matrix(args.T_flange_grasp, "--T-flange-grasp")
    if T_flange_grasp is None:
        T_flange_grasp = np.eye(4)
        T_flange_grasp[2, 3] = 0.15
    grasps, frame = [], args.frame
    for k, g in enumerate(items):
        where = f"{args.grasps}: grasp {k}"
        try:
            if "joints" in g:
                if T_base_camera is None:
                    raise CliError(f"{where}: joint angles need --T-base-camera")
                pose = robot.fk(np.asarray(g["joints"], float)) @ T_flange_grasp
                frame = "base"
            elif "pose" in g:
                pose = np.asarray(g["pose"], float)
            else:
                raise CliError(f"{where}: needs 'pose' (4x4) or 'joints'")
            if "width" not in g:
                raise CliError(f"{where}: needs 'width' (m)")
            tags = g.get("tags", [])
            if not isinstance(tags, list) or not all(isinstance(t, str) for t in tags):
                raise CliError(f"{where}: 'tags' must be a list of strings")
            grasps.append(Grasp(str(g.get("name", f"grasp_{k}")), pose, float(g["width"]), tags))
        except (TypeError, ValueError) as e:
            raise CliError(f"{where}: {e}") from None
    if frame == "base":
        if T_base_camera is None:
            raise CliError("--frame base needs --T-base-camera")
        tmpl = teach_template(args.category, args.name, cloud, grasps, T_base_camera=T_base_camera, normals=normals)
    else:
        tmpl = teach_template(args.category, args.name, cloud, grasps, normals=normals)
    db_dir = Path(args.templates)
    db = TemplateDatabase.load(str(db_dir)) if (db_dir / "templates.json").exists() else TemplateDatabase()
    if db.find(args.name) >= 0:
        if not args.replace:
            raise CliError(f"{db_dir}: already has a template '{args.name}' (use --replace)")
        db.remove(args.name)
    db.add(tmpl)
    db.save(str(db_dir))
    print(f"taught '{args.name}' ({args.category}): {len(cloud)} points "
          f"({'normals from the ' + ('mesh' if args.mesh else 'file') if normals is not None else 'normals estimated'}), "
          f"{len(grasps)} grasps -> {db_dir} ({len(db)} templates)")
    return 0


def _planner(args, scene: Optional[np.ndarray] = None):
    from . import Planner, PlannerConfig

    config = PlannerConfig.load(args.config) if args.config else PlannerConfig()
    if args.T_base_camera == "table":
        if scene is None:
            raise CliError("--T-base-camera table needs a scene (--scene or --depth) with a table in it")
        T, plane = table_camera_pose(scene)
        config.T_base_camera = T
        if config.table_plane is None:
            config.table_plane = plane
        print("graspxfer plan: --T-base-camera table: the robot base placed on the scene's table plane "
              "(a trial pose, not a calibration): " + " ".join(f"{v:.4g}" for v in T.reshape(-1)), file=sys.stderr)
    else:
        frames = getattr(args, "calib_frames", None) or (None, None)
        T = _matrix(args.T_base_camera, "--T-base-camera", *frames)
        if T is not None:
            config.T_base_camera = T
        elif not (args.config and _sets_key(args.config, "T_base_camera")):
            # An identity camera pose would send the robot to grasps in the camera's frame.
            raise CliError("no camera pose: give --T-base-camera (16 numbers, row-major, or a file holding them; "
                           "'table' for a trial pose on the scene's table plane) or set T_base_camera in the "
                           "--config file")
    if getattr(args, "roi", None) is not None:
        seg = config.segmentation
        seg.roi, seg.roi_frame = _roi(args.roi, args.roi_frame)
        seg.crop = True
        # A workspace box holds the support, not the floor and walls a whole view may show: the
        # further planes of max_planes would find the flattest side of an object instead.
        seg.max_planes = min(seg.max_planes, 1)
        config.segmentation = seg
    return Planner(_database(args.templates), _robot(args), config)


def _sets_key(path: str, key: str) -> bool:
    """Whether a JSON or YAML config file sets a top-level `key`."""
    import re

    try:
        text = _read_small_file(path, "config file").decode("utf-8", errors="replace")
    except CliError:
        return False
    return re.search(rf'^\s*["\']?{re.escape(key)}["\']?\s*:', text, re.MULTILINE) is not None


def _plan_input(args):
    """(cloud (N, 3) camera frame, NaN rows allowed, normals or None, what, colours (N, 3) or None) of
    graspxfer plan."""
    from . import io

    given = [n for n in ("scene", "depth", "mesh", "bag") if getattr(args, n, None)]
    if len(given) != 1:
        raise CliError("give the input as one of --scene (a cloud file), --depth (a depth image), --bag (a ROS 2 "
                       f"bag) or --mesh (an object mesh, with --object); got {', '.join('--' + g for g in given) or 'none'}")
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
        pts = np.asarray(data.points)
        valid = int(np.isfinite(pts).all(axis=1).sum())
        print(f"graspxfer plan: {args.depth}: {data.width} x {data.height} depth image, {valid} pixels with depth",
              file=sys.stderr)
        if valid == 0:
            raise CliError(f"{args.depth}: no pixel has a valid depth (check --depth-scale)")
        colors = np.asarray(data.colors) if data.colors.shape[0] == pts.shape[0] else None
        return np.ascontiguousarray(pts), None, args.depth, colors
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
            raise CliError(f"{args.bag}: name the input: --cloud-topic, or --depth-topic with --info-topic "
                           f"(topics: {', '.join(f'{t} ({k})' for t, k in kinds.items()) or 'none'})")
    if cloud_topic:
        if depth_topic or args.info_topic or args.rgb_topic:
            raise CliError("--cloud-topic or --depth-topic/--info-topic/--rgb-topic, not both")
        c = bags.read_cloud(args.bag, cloud_topic, stamp)
        print(f"graspxfer plan: {args.bag}: {cloud_topic}: {c.width} x {c.height} points, frame {c.frame_id!r}",
              file=sys.stderr)
        return np.ascontiguousarray(c.points), None, args.bag, c.colors
    if not args.info_topic:
        raise CliError("--depth-topic needs --info-topic (the sensor_msgs/CameraInfo of the depth image)")
    f = bags.read_depth(args.bag, depth_topic, args.info_topic, args.rgb_topic, stamp, args.depth_scale)
    data = io.cloud_from_depth(f.depth, f.K, 1.0, f.rgb)
    pts = np.asarray(data.points)
    valid = int(np.isfinite(pts).all(axis=1).sum())
    print(f"graspxfer plan: {args.bag}: {depth_topic}: {data.width} x {data.height} depth image, {valid} pixels "
          f"with depth, frame {f.frame_id!r}", file=sys.stderr)
    if valid == 0:
        raise CliError(f"{args.bag}: {depth_topic}: no pixel has a valid depth (check --depth-scale)")
    colors = np.asarray(data.colors) if data.colors.shape[0] == pts.shape[0] else None
    return np.ascontiguousarray(pts), None, args.bag, colors


def cmd_plan(args) -> int:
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

        text = json.dumps(cell.to_moveit(plan, planner.config, base_frame=args.base_frame, flange_frame=args.flange_frame,
                                         finger_joints=tuple(args.finger_joints)), indent=2)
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
        report.plot_plan(args.picture, plan, scene_cloud=None if args.object else cloud,
                         object_cloud=cloud if args.object else None, T_plot_camera=T_plot)
        print(f"graspxfer plan: picture ({'camera' if args.camera_frame else 'robot base'} frame): {args.picture}",
              file=sys.stderr)
    print(f"graspxfer plan: {plan.status}: {plan.message}", file=sys.stderr)
    return 0 if ok else 1


def cmd_eval(args) -> int:
    """graspxfer eval (python/graspxfer/_cli_eval.py)."""
    from ._cli_eval import cmd_eval as run

    return run(args)


def _write_json(path: str, data) -> None:
    _write_out(path, json.dumps(data, indent=1) + "\n", "the results")


def _write_out(path, text: str, what: str) -> None:
    """An output file written whole or not at all (a full disk leaves the old file as it was)."""
    from ._files import write_atomically

    try:
        write_atomically(path, text)
    except OSError as e:
        raise CliError(f"cannot write {what}: {e}") from None


def _executor_args(s) -> None:
    from .batch import EXECUTORS

    s.add_argument("--executor", choices=EXECUTORS, default="serial",
                   help="where the work runs: serial (this process), process (local processes) or ray (a local Ray "
                        "instance, or the cluster at --ray-address; needs pip install 'graspxfer[cluster]')")
    s.add_argument("--workers", type=_positive_int, default=None,
                   help="parallel workers (default: 1 for serial, else this machine's CPUs)")
    s.add_argument("--ray-address", default=None, metavar="HOST:PORT",
                   help="the Ray cluster to run on (started with `ray start --head`; 'auto' on a cluster machine); "
                        "default: a local Ray instance with --workers CPUs")
    s.add_argument("--threads", type=_non_negative_int, default=None,
                   help="planner threads per worker (PlannerConfig.num_threads; default: the config's for serial, "
                        "else 1; 0 = all cores)")
    s.add_argument("--json", default=None, metavar="PATH",
                   help="also write every object's outcome (no timings) as JSON: the same for every executor")


def _int_at_least(lowest: int):
    """An argparse type: a whole number >= `lowest`."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if v < lowest:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {lowest}, got {text!r}")
        return v

    return parse


_positive_int = _int_at_least(1)
_non_negative_int = _int_at_least(0)


# ----------------------------------------------------------------------------------------------
# Physics (graspxfer.sim): demo --physics, eval --physics, simulate


def _sim_options(args):
    from . import sim

    opts = sim.SimOptions()
    for name in ("grip_force", "friction", "density"):
        v = getattr(args, name, None)
        if v is not None:
            setattr(opts, name, v)
    if getattr(args, "decomposition", None):
        opts.decomposition.method = args.decomposition
    opts.validate()
    return opts


def _sim_args(s) -> None:
    s.add_argument("--grip-force", type=float, default=None, metavar="N",
                   help="finger force limit in N (default 100, a 2F-85 class gripper)")
    s.add_argument("--friction", type=float, default=None, help="friction coefficient of every contact (default 0.8)")
    s.add_argument("--density", type=float, default=None, metavar="KG_M3", help="object density (default 1000 kg/m^3)")
    s.add_argument("--decomposition", choices=["auto", "coacd", "grid", "hull"], default=None,
                   help="convex decomposition of concave meshes (default auto: convex parts as they are, the rest by grid)")


def _print_physics_summary(demo, res) -> None:
    print("\nGrasp execution in physics (graspxfer.sim; paper, real robot: 18.8/20)")
    _print_table(*demo.physics_table(res))
    secs = [r.physics_seconds for r in res.objects if r.physics_seconds > 0]
    cpu = [r.physics_cpu_seconds for r in res.objects if r.physics_seconds > 0] or [0.0]
    print(f"\ngrasp success {100 * res.physics_rate:.1f}% = {20 * res.physics_rate:.1f}/20 (paper 18.8/20); "
          f"per simulated grasp: CPU time median {float(np.median(cpu)):.2f} s, p90 {float(np.percentile(cpu, 90)):.2f} s; "
          f"wall time median {float(np.median(secs)) if secs else 0.0:.2f} s")


def _eval_physics(simulator, T_table_object: np.ndarray, T_table_camera: np.ndarray, plan):
    """eval's trial in physics: the world is the table frame (z up, the table at z = 0), the mesh
    resting on it at T_table_object as eval placed it."""
    return simulator.run(T_table_object, T_table_camera @ plan.T_camera_grasp, float(plan.grasp.width))


def _load_plan_grasp(path: Path):
    """(T_camera_grasp, T_base_grasp, width) of a plan JSON (GraspPlan.to_json, or a ScenePlan's chosen object)."""
    try:
        data = json.loads(_read_small_text(path, "plan"))
    except json.JSONDecodeError as e:
        raise CliError(f"{path}: cannot read the plan: {e}") from None
    if isinstance(data, dict) and "objects" in data and "chosen" not in data:
        k = data.get("chosen_object", -1)
        if not isinstance(k, int) or k < 0 or k >= len(data["objects"]):
            raise CliError(f"{path}: the scene plan has no chosen object (status {data.get('status')!r})")
        data = data["objects"][k]
    chosen = data.get("chosen") if isinstance(data, dict) else None
    if not isinstance(chosen, dict) or "T_camera_grasp" not in chosen:
        raise CliError(f"{path}: the plan has no chosen grasp (status {data.get('status') if isinstance(data, dict) else None!r})")
    T_cg = np.asarray(chosen["T_camera_grasp"], float)
    T_bg = np.asarray(chosen.get("T_base_grasp", chosen["T_camera_grasp"]), float)
    # width_m since plan schema 2; plans written before it say "width".
    width = chosen.get("width_m", chosen.get("width"))
    if width is None:
        raise CliError(f"{path}: the chosen grasp has no width_m")
    return T_cg, T_bg, float(width)


def cmd_simulate(args) -> int:
    from . import GripperModel, io, sim

    T_cg, T_bg, width = _load_plan_grasp(Path(args.plan))
    scale = args.scale if args.scale is not None else (0.001 if "_mm" in Path(args.mesh).stem else 1.0)
    m = io.read_mesh(args.mesh, scale)
    mesh = (np.asarray(m.vertices), np.asarray(m.triangles))
    T_co = _matrix(args.T_camera_object, "--T-camera-object")
    T_co = np.eye(4) if T_co is None else T_co
    # World = the robot base frame (z up), shifted so the table (z = 0) touches the object's lowest point.
    T_base_camera = T_bg @ np.linalg.inv(T_cg)
    T_bo = T_base_camera @ T_co
    lowest = float((mesh[0] @ T_bo[:3, :3].T + T_bo[:3, 3])[:, 2].min())
    shift = np.eye(4)
    shift[2, 3] = -lowest
    opts = _sim_options(args)
    opts.table = not args.no_table
    gripper = GripperModel()
    if args.config:
        from . import PlannerConfig

        gripper = PlannerConfig.load(args.config).gripper
    simulator = sim.Simulator(mesh, gripper, opts)
    T_wo, T_wg = shift @ T_bo, shift @ T_bg
    if args.picture:
        from .sim import render

        path, r, note = render.render_phases(simulator, T_wo, T_wg, width, args.picture)
        print(f"graspxfer simulate: {note}" + (f": {path}" if path else ""), file=sys.stderr)
    else:
        r = simulator.run(T_wo, T_wg, width)
    if args.json:
        print(json.dumps(r.to_dict(), indent=1, default=float))
    else:
        print(f"{r.outcome}: {r.message}")
        print(f"lift height {1e3 * r.lift_height:.1f} mm, slip {1e3 * r.slip:.1f} mm, opening {1e3 * r.opening:.1f} mm, "
              f"mass {r.mass:.3f} kg, {r.sim_time:.2f} s simulated in {r.wall_time:.2f} s")
    return 0 if r.success else 1


def cmd_config(args) -> int:
    from . import PlannerConfig
    from .planner import config_yaml

    config = PlannerConfig.load(args.config) if args.config else PlannerConfig()
    T = _matrix(args.T_base_camera, "--T-base-camera")
    if T is not None:
        config.T_base_camera = T
    text = config_yaml(config, header="graspxfer planner config: every field, with its documentation.\n"
                                      "Load with graspxfer.PlannerConfig.load(path) or graspxfer plan --config path;\n"
                                      "every field is optional (missing ones keep their defaults).")
    if args.out:
        _write_out(args.out, text, "the config")
        print(f"graspxfer config: wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = argparse.ArgumentParser(prog="graspxfer", description="Category-level grasp transfer with non-rigid registration.")
    p.add_argument("--version", action="version", version=f"graspxfer {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def robot_args(s):
        s.add_argument("--robot", help="URDF of the robot (default: the built-in FANUC LR Mate 200iD/7L)")
        s.add_argument("--base", default="base_link", help="base link of the chain (with --robot)")
        s.add_argument("--tip", default="tool0", help="tip link of the chain (with --robot)")

    d = sub.add_parser("demo", help="the paper's experiment on the built-in data; writes a report")
    d.add_argument("--objects-per-category", type=int, default=20, help="test objects per category (default 20)")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--view", choices=["full", "stereo", "partial"], default="full", help="simulated sensor view")
    d.add_argument("--out", default="reports/demo", help="report folder (default reports/demo)")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.add_argument("--shape-weight", type=_non_negative, default=None, metavar="W",
                   help="weight of the local-shape term in recognition (RecognitionOptions.shape_weight; "
                        "default: the library's, 0 = registration alone)")
    d.add_argument("--intrinsic-weight", type=_non_negative, default=None, metavar="W",
                   help="weight of the canonical-form (bending-invariant) score in recognition "
                        "(RecognitionOptions.intrinsic_weight; default: the library's, 0 = the warp's residual alone)")
    d.add_argument("--physics", action="store_true",
                   help="execute each chosen grasp in physics (graspxfer.sim, needs pip install 'graspxfer[sim]')")
    _sim_args(d)
    _executor_args(d)
    d.set_defaults(func=cmd_demo)

    def mesh_args(s, what):
        s.add_argument("--mesh", help=f"{what} as a triangle mesh (.obj/.ply), sampled by area with outward normals")
        s.add_argument("--mesh-points", type=int, default=2000, help="points sampled from --mesh (default 2000)")
        s.add_argument("--mesh-scale", type=_positive, default=None, metavar="M",
                       help="metres per mesh unit (default 0.001 for *_mm files, else 1)")
        s.add_argument("--seed", type=int, default=0, help="seed of the mesh sampling (default 0)")

    t = sub.add_parser("teach", help="build or extend a template database from a cloud or mesh and taught grasps")
    t.add_argument("--cloud", help="object cloud (.pcd/.ply), camera frame; its normals are used when it has them")
    mesh_args(t, "the object")
    t.add_argument("--grasps", required=True, help="JSON list of {name, pose (4x4) | joints (rad), width (m), tags}")
    t.add_argument("--category", required=True)
    t.add_argument("--name", required=True, help="template name (unique in the database)")
    t.add_argument("--templates", required=True, help="template database folder (created if missing)")
    t.add_argument("--frame", choices=["camera", "base"], default="camera", help="frame of the grasp poses")
    t.add_argument("--T-base-camera", help="camera pose in the robot base frame (16 numbers or a file)")
    t.add_argument("--T-flange-grasp", help="grasp centre in the tip frame for joint-angle grasps (default 0.15 m along z)")
    t.add_argument("--replace", action="store_true", help="replace a template of the same name")
    robot_args(t)
    t.set_defaults(func=cmd_teach)

    pl = sub.add_parser(
        "plan", help="plan a grasp on a scene (cloud or depth image) or one object and write the plan as JSON",
        description="Plan a grasp. Input: --scene CLOUD, --depth IMAGE [--intrinsics K] [--rgb C], or one object "
                    "(--object with --scene CLOUD or --mesh MESH). Example, the 6-DOF GraspNet frame with the "
                    "built-in templates: graspxfer plan --depth graspnet6dof_blue_mug.npy --templates builtin "
                    "--T-base-camera table --picture plan.png --out plan.json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    pl.add_argument("--scene", help="scene cloud (.pcd/.ply), camera frame (with --object: one segmented object)")
    pl.add_argument("--depth", help="depth image: 16-bit PNG (millimetres unless --depth-scale), .npy/.npz (metres "
                                    "for floats), or a .npy/.npz frame holding depth, K and image (6-DOF GraspNet)")
    pl.add_argument("--intrinsics", help="camera intrinsics for --depth: .json/.yaml with fx, fy, cx, cy or a 3x3 K "
                                         "(camera_matrix, ROS camera_info), or .npy/.txt K (not needed when the "
                                         "depth file holds K)")
    pl.add_argument("--rgb", help="colour image aligned to --depth (.png, .jpg, .npy)")
    pl.add_argument("--bag", help="a ROS 2 bag (folder or file; sqlite3 or MCAP; needs graspxfer[ros]): the scene "
                                  "from --cloud-topic, or from --depth-topic with --info-topic (and --rgb-topic)")
    pl.add_argument("--cloud-topic", help="--bag: the sensor_msgs/PointCloud2 topic (default: the bag's only one)")
    pl.add_argument("--depth-topic", help="--bag: the depth sensor_msgs/Image topic (16UC1 mm or 32FC1 m)")
    pl.add_argument("--info-topic", help="--bag: the sensor_msgs/CameraInfo topic of the depth image")
    pl.add_argument("--rgb-topic", help="--bag: a colour sensor_msgs/Image registered to the depth image")
    pl.add_argument("--stamp", help="--bag: the message nearest to this time (seconds or nanoseconds since the "
                                    "epoch; default: the first)")
    pl.add_argument("--depth-scale", type=_positive, default=None, metavar="M",
                    help="metres per depth unit (default: the intrinsics file's depth_scale, else 0.001 for "
                         "integer images, 1 for float images)")
    mesh_args(pl, "one object (with --object)")
    pl.add_argument("--templates", required=True,
                    help="template database folder, or 'builtin' for the demo templates (" + ", ".join(
                        ("cup", "wrench", "pliers", "cable_adapter", "toy_manipulator", "toy_humanoid")) + ")")
    pl.add_argument("--config", help="planner config (.json/.yaml; every field: examples/cell.yaml)")
    pl.add_argument("--T-base-camera", help="camera pose in the robot base frame: 16 numbers row-major, "
                                            "'x y z qx qy qz qw', or a file: .json/.txt matrix, an easy_handeye2 "
                                            ".calib, a TransformStamped/TFMessage .yaml (graspxfer.cell); 'table': a "
                                            "trial pose with the robot base on the scene's table plane (no "
                                            "calibration needed, not a calibration)")
    pl.add_argument("--calib-frames", nargs=2, metavar=("BASE", "CAMERA"),
                    help="the frame names the --T-base-camera file must name (when it names frames): the robot "
                         "base frame and the camera frame")
    pl.add_argument("--background", help="empty-workspace snapshot for background subtraction")
    pl.add_argument("--roi", type=float, nargs=6, metavar=("XMIN", "YMIN", "ZMIN", "XMAX", "YMAX", "ZMAX"),
                    help="region of interest: segment only the points inside this axis-aligned box (metres, in "
                         "--roi-frame); sets segmentation.crop and roi of the config, and removes only the "
                         "support plane inside it (segmentation.max_planes 1)")
    pl.add_argument("--roi-frame", choices=["base", "camera"], default="base",
                    help="frame of --roi: the robot base (default; placed by the camera pose) or the camera")
    pl.add_argument("--object", action="store_true", help="the input is one segmented object (--scene or --mesh)")
    pl.add_argument("--out", help="write the plan JSON here (default: stdout); keys: docs/plan_json.md")
    pl.add_argument("--format", choices=["plan", "moveit"], default="plan",
                    help="plan: graspxfer's plan JSON; moveit: moveit_msgs/Grasp and vision_msgs/Detection3D "
                         "fields as JSON (docs/cell.md)")
    pl.add_argument("--base-frame", default="base_link", help="--format moveit: the robot base frame's name")
    pl.add_argument("--flange-frame", default="tool0",
                    help="--format moveit: the name of the link the gripper is mounted on (MoveIt's grasp pose is its pose)")
    pl.add_argument("--finger-joints", nargs="+", default=["finger_joint"],
                    help="--format moveit: the gripper's finger joint names (each at half the opening)")
    pl.add_argument("--picture", help="write a PNG of the plan: every cluster with its category and why it "
                                      "failed, the chosen grasp when there is one")
    pl.add_argument("--camera-frame", action="store_true", help="draw the picture in the camera frame "
                                                                "(default: the robot base frame, z up)")
    robot_args(pl)
    pl.set_defaults(func=cmd_plan)

    e = sub.add_parser("eval", help="classification and grasp statistics over a folder of objects")
    e.add_argument("--objects", required=True,
                   help="folder of meshes (.obj/.ply; *_mm files in millimetres) and clouds (.pcd, *_points_m.ply), "
                        "one sub-folder per category")
    e.add_argument("--templates", required=True, help="template database folder, or 'builtin' for the demo templates")
    e.add_argument("--categories", metavar="MAP.json",
                   help='JSON object mapping folder names to template categories, e.g. {"cups": "cup"}')
    e.add_argument("--category", metavar="NAME", help="the true category of every object (instead of folder names)")
    e.add_argument("--config", help="planner config (.json/.yaml)")
    e.add_argument("--T-base-camera", help="camera pose in the robot base frame (default: the demo cell's camera, "
                                           "above the table looking down at 45 deg)")
    e.add_argument("--table-xy", type=float, nargs=2, default=(0.45, 0.0), metavar=("X", "Y"),
                   help="where objects rest on the table (z = 0 of the base frame), m (default 0.45 0)")
    e.add_argument("--view", choices=["full", "partial"], default="full",
                   help="full: points over the whole surface; partial: what the camera sees of it")
    e.add_argument("--yaws", type=_positive_int, default=5, help="random yaws per object, each resting in its stable pose (default 5)")
    e.add_argument("--points", type=_positive_int, default=1000, help="points sampled from meshes (default 1000)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--skip-clouds", action="store_true", help="evaluate the meshes only (skip .pcd and *_points_m.ply)")
    e.add_argument("--out", default="reports/eval", help="report folder: eval.json, confusion.png, one picture per "
                                                         "object (default reports/eval)")
    e.add_argument("--no-pictures", action="store_true", help="no per-object pictures")
    e.add_argument("--physics", action="store_true",
                   help="execute each planned grasp in physics on the mesh (resting on the table; needs graspxfer[sim])")
    _sim_args(e)
    robot_args(e)
    _executor_args(e)
    e.set_defaults(func=cmd_eval)

    c = sub.add_parser("config", help="print a planner config as YAML with every field documented")
    c.add_argument("--config", help="start from this config file (default: the defaults)")
    c.add_argument("--T-base-camera", help="set the camera pose (16 numbers or a file)")
    c.add_argument("--out", help="write it here (default: stdout)")
    c.set_defaults(func=cmd_config)

    si = sub.add_parser("simulate", help="replay a plan's chosen grasp in physics (graspxfer.sim)")
    si.add_argument("--mesh", required=True, help="the object's mesh (.ply/.obj; *_mm files are scaled by 0.001)")
    si.add_argument("--plan", required=True, help="plan JSON written by graspxfer plan")
    si.add_argument("--T-camera-object", help="the mesh's pose in the camera frame (default identity: the mesh is "
                                              "in the camera frame, as the cloud was)")
    si.add_argument("--scale", type=float, default=None, help="mesh unit in metres (default: 0.001 for *_mm files, else 1)")
    si.add_argument("--config", help="planner config whose gripper to use (default: the default GripperModel)")
    si.add_argument("--no-table", action="store_true", help="no table: the object floats until grasped")
    si.add_argument("--picture", help="write a PNG strip of the phases (needs MuJoCo's offscreen renderer; skipped if absent)")
    si.add_argument("--json", action="store_true", help="print the SimResult as JSON")
    _sim_args(si)
    si.set_defaults(func=cmd_simulate)
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from . import Error

    try:
        return int(args.func(args))
    except (CliError, Error, ValueError, OSError) as e:
        print(f"graspxfer {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("graspxfer: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
