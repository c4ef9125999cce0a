"""The ``graspxfer`` command: demo, teach, plan, eval, simulate.

Bad arguments and files exit with status 2 and one line on stderr, never a traceback.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Optional, Sequence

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


def _matrix(text: Optional[str], name: str) -> Optional[np.ndarray]:
    """A 4x4 pose from a .json/.txt file or 16 comma/space-separated numbers."""
    if text is None:
        return None
    p = Path(text)
    try:
        if p.exists():
            raw = p.read_text()
            values = json.loads(raw) if p.suffix == ".json" else [float(v) for v in raw.replace(",", " ").split()]
        else:
            values = [float(v) for v in text.replace(",", " ").split()]
        T = np.asarray(values, dtype=float).reshape(4, 4)
    except (ValueError, json.JSONDecodeError) as e:
        raise CliError(f"{name}: expected a 4x4 matrix (16 numbers, or a .json/.txt file holding them): {e}")
    return T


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
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CliError(f"{path}: cannot read the grasp file: {e}")
    items = data["grasps"] if isinstance(data, dict) and "grasps" in data else data
    if not isinstance(items, list) or not items:
        raise CliError(f"{path}: expected a list of grasps (or {{'grasps': [...]}})")
    return items, Grasp


def cmd_teach(args) -> int:
    from . import TemplateDatabase, io, teach_template

    cloud = io.read_cloud(args.cloud)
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
        grasps.append(Grasp(str(g.get("name", f"grasp_{k}")), pose, float(g["width"]), list(g.get("tags", []))))
    if frame == "base":
        if T_base_camera is None:
            raise CliError("--frame base needs --T-base-camera")
        tmpl = teach_template(args.category, args.name, cloud, grasps, T_base_camera=T_base_camera)
    else:
        tmpl = teach_template(args.category, args.name, cloud, grasps)
    db_dir = Path(args.templates)
    db = TemplateDatabase.load(str(db_dir)) if (db_dir / "templates.json").exists() else TemplateDatabase()
    if db.find(args.name) >= 0:
        if not args.replace:
            raise CliError(f"{db_dir}: already has a template '{args.name}' (use --replace)")
        db.remove(args.name)
    db.add(tmpl)
    db.save(str(db_dir))
    print(f"taught '{args.name}' ({args.category}): {len(cloud)} points, {len(grasps)} grasps -> {db_dir} "
          f"({len(db)} templates)")
    return 0


def _planner(args):
    from . import Planner, PlannerConfig, TemplateDatabase

    config = PlannerConfig.load(args.config) if args.config else PlannerConfig()
    T = _matrix(args.T_base_camera, "--T-base-camera")
    if T is not None:
        config.T_base_camera = T
    elif not (args.config and _sets_key(args.config, "T_base_camera")):
        # An identity camera pose would send the robot to grasps in the camera's frame.
        raise CliError("no camera pose: give --T-base-camera (16 numbers, row-major, or a file holding them) "
                       "or set T_base_camera in the --config file")
    return Planner(TemplateDatabase.load(args.templates), _robot(args), config)


def _sets_key(path: str, key: str) -> bool:
    """Whether a JSON or YAML config file sets a top-level `key`."""
    import re

    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return False
    return re.search(rf'^\s*["\']?{re.escape(key)}["\']?\s*:', text, re.MULTILINE) is not None


def cmd_plan(args) -> int:
    from . import io

    data = io.read_cloud_data(args.scene)
    planner = _planner(args)
    cloud = np.ascontiguousarray(data.points)
    if args.object:
        normals = np.ascontiguousarray(data.normals) if len(data.normals) == len(cloud) else None
        plan = planner.plan(cloud, normals)
        text, ok, chosen = plan.to_json(), plan.ok(), plan
    else:
        background = io.read_cloud(args.background) if args.background else None
        plan = planner.plan_scene(cloud, background)
        text, ok = plan.to_json(), plan.ok()
        chosen = plan.chosen() if ok else None
    if args.out:
        Path(args.out).write_text(text + "\n")
    else:
        print(text)
    if args.picture:
        from . import report

        if chosen is not None:
            clusters = [o.cloud for o in plan.segmentation.objects] if not args.object else [cloud]
            labels = [p.category for p in plan.objects] if not args.object else [plan.category]
            report.plot_scene(args.picture, cloud, clusters, labels, (chosen.T_camera_grasp, chosen.grasp.width))
        else:
            report.plot_scene(args.picture, cloud, [], [], None)
    print(f"graspxfer plan: {plan.status}: {plan.message}", file=sys.stderr)
    return 0 if ok else 1


def _is_cloud_file(path: Path) -> bool:
    return path.suffix.lower() == ".pcd" or path.name.endswith("_points_m.ply")


def _eval_state(templates: str, config: Optional[str], robot: tuple, threads: Optional[int], physics: bool,
                sim_options) -> dict:
    """An eval worker: its Planner (templates prepared once) and, with physics, a Simulator per mesh."""
    from types import SimpleNamespace

    from . import Planner, PlannerConfig, TemplateDatabase

    cfg = PlannerConfig.load(config) if config else PlannerConfig()
    if threads is not None:
        cfg.num_threads = int(threads)
    planner = Planner(TemplateDatabase.load(templates), _robot(SimpleNamespace(robot=robot[0], base=robot[1], tip=robot[2])),
                      cfg)
    return {"planner": planner, "physics": physics, "sim_options": sim_options, "bases": {}, "simulators": {}}


def _eval_base(state: dict, path: Path, sample_seed: Optional[int], points: int) -> np.ndarray:
    from . import io

    key = (str(path), sample_seed, points)
    if key not in state["bases"]:
        if _is_cloud_file(path):
            base = io.read_cloud(str(path))
        else:
            scale = 0.001 if "_mm" in path.stem else 1.0
            base = io.sample_surface(io.read_mesh(str(path), scale), points, sample_seed)
        state["bases"] = {key: base}  # trials of one object come in a row: keep one
    return state["bases"][key]


def _eval_trial(state: dict, trial: tuple) -> dict:
    """One eval trial (an object at one yaw, and its grasp in physics): what it gave, no timings."""
    path, truth, sample_seed, points, a = trial
    path = Path(path)
    base = _eval_base(state, path, sample_seed, points)
    R = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    cloud = np.ascontiguousarray((base - base.mean(0)) @ R.T + np.array([0.0, 0.0, 0.6]))
    planner = state["planner"]
    plan = planner.plan(cloud)
    out = {"object": path.name, "category": truth, "yaw": float(a), "predicted": plan.category, "status": plan.status,
           "executable": bool(plan.ok()), "held": None}
    if state["physics"] and not _is_cloud_file(path):
        if str(path) not in state["simulators"]:
            state["simulators"] = {str(path): _eval_simulator(state["sim_options"], path, planner)}
        out["held"] = bool(plan.ok() and _eval_physics(state["simulators"][str(path)], base.mean(0), R, plan).success)
    return out


def cmd_eval(args) -> int:
    from . import PlannerConfig, TemplateDatabase, batch

    # Bad inputs fail here, once, with the file's own message (the workers read them again).
    TemplateDatabase.load(args.templates)
    if args.config:
        PlannerConfig.load(args.config)
    files = sorted(p for p in Path(args.objects).rglob("*") if p.suffix.lower() in (".obj", ".ply", ".pcd"))
    if not files:
        raise CliError(f"{args.objects}: no .obj, .ply or .pcd files")
    sim_options = _sim_options(args) if args.physics else None
    # The random draws in the order of a serial run: each mesh's sampling seed, then its yaws.
    rng = np.random.default_rng(args.seed)
    trials = []
    for f in files:
        sample_seed = None if _is_cloud_file(f) else int(rng.integers(1 << 31))
        for _ in range(args.yaws):
            trials.append((str(f), f.parent.name, sample_seed, args.points, float(rng.uniform(0, 2 * np.pi))))
    threads = args.threads if args.threads is not None else (None if args.executor == "serial" else 1)
    state_args = (args.templates, args.config, (args.robot, args.base, args.tip), threads, args.physics, sim_options)
    outcomes = batch.run_batch(_eval_state, state_args, _eval_trial, trials, executor=args.executor,
                               workers=args.workers, ray_address=args.ray_address)
    rows, correct, total, held_total = [], 0, 0, 0
    for f in files:
        mine = [o for o, t in zip(outcomes, trials) if t[0] == str(f)]
        hits = sum(o["predicted"] == o["category"] for o in mine)
        executable = sum(o["executable"] for o in mine)
        held = sum(bool(o["held"]) for o in mine)
        correct, total = correct + hits, total + args.yaws
        rows.append([f.name, f.parent.name, f"{hits}/{args.yaws}", f"{executable}/{args.yaws}"])
        if args.physics:
            rows[-1].append(f"{held}/{args.yaws}" if not _is_cloud_file(f) else "no mesh")
            held_total = held_total + held
    headers = ["object", "category", "recognised", "executable"] + (["held (physics)"] if args.physics else [])
    _print_table(headers, rows)
    print(f"\naccuracy {100.0 * correct / max(1, total):.1f}% over {total} trials")
    if args.physics:
        print(f"grasp success in physics {100.0 * held_total / max(1, total):.1f}% over {total} trials "
              f"(paper, real robot: 18.8/20 = 94%)")
    if args.json:
        _write_json(args.json, {"command": "eval", "accuracy": correct / max(1, total), "trials": outcomes})
    return 0


def _write_json(path: str, data) -> None:
    try:
        Path(path).write_text(json.dumps(data, indent=1) + "\n")
    except OSError as e:
        raise CliError(f"{path}: cannot write the results: {e}")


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


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return v


def _non_negative_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return v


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
    print(f"\ngrasp success {100 * res.physics_rate:.1f}% = {20 * res.physics_rate:.1f}/20 (paper 18.8/20); "
          f"wall time per simulated grasp: median {float(np.median(secs)) if secs else 0.0:.2f} s")


def _eval_simulator(sim_options, path: Path, planner):
    """A Simulator for a mesh file of eval (None for clouds: nothing to simulate)."""
    from . import io, sim

    if _is_cloud_file(path):
        return None
    scale = 0.001 if "_mm" in path.stem else 1.0
    m = io.read_mesh(str(path), scale)
    return sim.Simulator((np.asarray(m.vertices), np.asarray(m.triangles)), planner.config.gripper, sim_options)


def _eval_physics(simulator, centre: np.ndarray, R: np.ndarray, plan):
    """eval's trial in physics. eval places the mesh (z up) at yaw R, its centre at (0, 0, 0.6) in the
    camera frame; the cell's world is that frame shifted so the table touches the object's lowest point."""
    T_camera_object = np.eye(4)
    T_camera_object[:3, :3] = R
    T_camera_object[:3, 3] = np.array([0.0, 0.0, 0.6]) - R @ centre
    lowest = float((simulator.vertices @ R.T + T_camera_object[:3, 3])[:, 2].min())
    T_world_camera = np.eye(4)
    T_world_camera[2, 3] = -lowest
    return simulator.run(T_world_camera @ T_camera_object, T_world_camera @ plan.T_camera_grasp, float(plan.grasp.width))


def _load_plan_grasp(path: Path):
    """(T_camera_grasp, T_base_grasp, width) of a plan JSON (GraspPlan.to_json, or a ScenePlan's chosen object)."""
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CliError(f"{path}: cannot read the plan: {e}")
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
    return T_cg, T_bg, float(chosen["width"])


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

    t = sub.add_parser("teach", help="build or extend a template database from a cloud and taught grasps")
    t.add_argument("--cloud", required=True, help="object cloud (.pcd/.ply), camera frame")
    t.add_argument("--grasps", required=True, help="JSON list of {name, pose (4x4) | joints, width, tags}")
    t.add_argument("--category", required=True)
    t.add_argument("--name", required=True, help="template name (unique in the database)")
    t.add_argument("--templates", required=True, help="template database folder (created if missing)")
    t.add_argument("--frame", choices=["camera", "base"], default="camera", help="frame of the grasp poses")
    t.add_argument("--T-base-camera", help="camera pose in the robot base frame (16 numbers or a file)")
    t.add_argument("--T-flange-grasp", help="grasp centre in the tip frame for joint-angle grasps (default 0.15 m along z)")
    t.add_argument("--replace", action="store_true", help="replace a template of the same name")
    robot_args(t)
    t.set_defaults(func=cmd_teach)

    pl = sub.add_parser("plan", help="plan a grasp on a scene (or one object) and write the GraspPlan as JSON")
    pl.add_argument("--scene", required=True, help="scene cloud (.pcd/.ply), camera frame")
    pl.add_argument("--templates", required=True, help="template database folder")
    pl.add_argument("--config", help="planner config (.json/.yaml)")
    pl.add_argument("--T-base-camera", help="camera pose in the robot base frame (16 numbers or a file)")
    pl.add_argument("--background", help="empty-workspace snapshot for background subtraction")
    pl.add_argument("--object", action="store_true", help="the cloud is one segmented object")
    pl.add_argument("--out", help="write the plan JSON here (default: stdout)")
    pl.add_argument("--picture", help="write a PNG of the plan")
    robot_args(pl)
    pl.set_defaults(func=cmd_plan)

    e = sub.add_parser("eval", help="classification and grasp statistics over a folder of objects")
    e.add_argument("--objects", required=True, help="folder of meshes/clouds; the parent folder name is the category")
    e.add_argument("--templates", required=True, help="template database folder")
    e.add_argument("--config", help="planner config (.json/.yaml)")
    e.add_argument("--yaws", type=int, default=5, help="random yaws per object (default 5)")
    e.add_argument("--points", type=int, default=1000, help="points sampled from meshes (default 1000)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--physics", action="store_true",
                   help="execute each planned grasp in physics on the mesh (z up, on a table; needs graspxfer[sim])")
    _sim_args(e)
    _executor_args(e)
    robot_args(e)
    e.set_defaults(func=cmd_eval)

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
