"""graspxfer eval: plan (and optionally simulate) every object of a folder, one sub-folder per
category, and report recognition, executability and why plans failed. Split from cli.py;
``graspxfer.cli.cmd_eval`` is ``run``."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Optional

import numpy as np

from ._cli_common import (
    CliError,
    _cloud_with_normals,
    _database,
    _executor_args,
    _matrix,
    _positive_int,
    _print_table,
    _progress,
    _read_small_file,
    _read_small_text,
    _robot,
    _sets_key,
    _write_json,
    _write_out,
    add_config_args,
    add_robot_args,
    add_subcommand,
)
from ._cli_sim import _eval_physics, _sim_args, _sim_options


def add_parser(sub) -> None:
    """Adds ``graspxfer eval`` to `sub`: the objects and their categories, the templates, the cell, the
    sampling, the report, physics, the arm and the executor."""
    e = add_subcommand(sub, "eval", run, help="classification and grasp statistics over a folder of objects")
    e.add_argument(
        "--objects",
        required=True,
        help="folder of meshes (.obj/.ply; *_mm files in millimetres) and clouds (.pcd, *_points_m.ply), "
        "one sub-folder per category",
    )
    e.add_argument("--templates", required=True, help="template database folder, or 'builtin' for the demo templates")
    e.add_argument(
        "--categories",
        metavar="MAP.json",
        help='JSON object mapping folder names to template categories, e.g. {"cups": "cup"}',
    )
    e.add_argument("--category", metavar="NAME", help="the true category of every object (instead of folder names)")
    add_config_args(
        e,
        "planner config (.json/.yaml)",
        "camera pose in the robot base frame (default: the demo cell's camera, above the table looking down at 45 deg)",
    )
    e.add_argument(
        "--table-xy",
        type=float,
        nargs=2,
        default=(0.45, 0.0),
        metavar=("X", "Y"),
        help="where objects rest on the table (z = 0 of the base frame), m (default 0.45 0)",
    )
    e.add_argument(
        "--view",
        choices=["full", "partial"],
        default="full",
        help="full: points over the whole surface; partial: what the camera sees of it",
    )
    e.add_argument(
        "--yaws",
        type=_positive_int,
        default=5,
        help="random yaws per object, each resting in its stable pose (default 5)",
    )
    e.add_argument("--points", type=_positive_int, default=1000, help="points sampled from meshes (default 1000)")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--skip-clouds", action="store_true", help="evaluate the meshes only (skip .pcd and *_points_m.ply)")
    e.add_argument(
        "--out",
        default="reports/eval",
        help="report folder: eval.json, confusion.png, one picture per object (default reports/eval)",
    )
    e.add_argument("--no-pictures", action="store_true", help="no per-object pictures")
    e.add_argument(
        "--physics",
        action="store_true",
        help="execute each planned grasp in physics on the mesh (resting on the table; needs graspxfer[sim])",
    )
    _sim_args(e)
    add_robot_args(e)
    _executor_args(e)


def _category_map(args, folders: list[str], known: list[str]) -> dict[str, str]:
    """Folder name -> true category: --category, else --categories map.json, else the folder name;
    warns for every folder whose category no template has (it can never be recognised)."""
    mapping: dict[str, str] = {}
    if args.category and args.categories:
        raise CliError("give --category NAME or --categories map.json, not both")
    if args.categories:
        try:
            raw = json.loads(_read_small_text(args.categories, "category map"))
        except json.JSONDecodeError as e:
            raise CliError(f"{args.categories}: cannot read the category map: {e}")
        if not isinstance(raw, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in raw.items()):
            raise CliError(
                f"{args.categories}: expected a JSON object of folder name -> category, "
                'e.g. {"cups": "cup", "wrenches": "wrench"}'
            )
        mapping = dict(raw)
        unused = sorted(set(mapping) - set(folders))
        if unused:
            print(f"graspxfer eval: warning: {args.categories}: no folder named {', '.join(unused)}", file=sys.stderr)
    out = {}
    for f in folders:
        out[f] = args.category or mapping.get(f, f)
        if out[f] not in known:
            import difflib

            near = difflib.get_close_matches(out[f].rstrip("s"), known, n=1, cutoff=0.6)
            hint = '{"' + f + '": "' + (near[0] if near else "<category>") + '"}'
            print(
                f"graspxfer eval: warning: folder '{f}' -> category '{out[f]}' matches no template category "
                f"({', '.join(known)}): its objects count as wrong; map it with --categories map.json "
                f"(e.g. {hint}) or --category NAME",
                file=sys.stderr,
            )
    return out


def _eval_files(root: Path) -> list[Path]:
    """The objects of an eval folder: meshes (.obj, .ply) and clouds (.pcd, *_points_m.ply)."""
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.suffix.lower() in (".obj", ".ply", ".pcd"))
    return files


def _is_cloud_file(f: Path) -> bool:
    return f.suffix.lower() == ".pcd" or f.name.endswith("_points_m.ply")


def run(args) -> int:
    """``graspxfer eval``: plan every object of --objects at --yaws poses, print the tables, write the report."""
    from . import batch

    root = Path(args.objects)
    if not root.is_dir():
        raise CliError(f"{args.objects}: not a folder")
    db = _database(args.templates)
    config, T_bc, T_camera_table = _eval_config(args)
    workers = _eval_workers(args, db, config)
    known = sorted({t.category for t in db.templates})
    files = _eval_files(root)
    if args.skip_clouds:
        files = [f for f in files if not _is_cloud_file(f)]
    if not files:
        raise CliError(f"{args.objects}: no .obj, .ply or .pcd files")
    folders = sorted({f.parent.name for f in files})
    truth_of = _category_map(args, folders, known)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sim_options = _sim_options(args) if args.physics else None
    tasks = _eval_tasks(args, files, truth_of)
    total_trials = len(tasks)
    where = "serial" if args.executor == "serial" else f"{args.executor}, {workers} workers"
    print(
        f"graspxfer eval: {len(files)} objects x {args.yaws} poses = {total_trials} plans against "
        f"{len(db)} templates ({', '.join(known)}); view {args.view}; {where}; report -> {out}",
        file=sys.stderr,
    )
    state_args = (
        _database_records(db),
        config.to_json(),
        _robot_spec(args),
        T_camera_table,
        T_bc,
        args.view,
        args.points,
        sim_options,
    )

    def tick(done: int, total: int) -> None:
        _progress(done, total, Path(tasks[done - 1][1]).name[:16] if args.executor == "serial" else "")

    outcomes = batch.run_batch(
        _eval_state,
        state_args,
        _eval_trial,
        tasks,
        executor=args.executor,
        workers=workers,
        ray_address=args.ray_address,
        progress=tick,
    )
    labels = known + sorted({truth_of[f] for f in folders} - set(known))
    confusion, held_total, results = _eval_results(files, tasks, outcomes, truth_of, labels, out)
    _eval_report(args, root, out, T_bc, known, truth_of, labels, confusion, held_total, results)
    return 0


def _eval_config(args):
    """(config, T_base_camera, T_camera_table) of eval: --config with the cell's camera and table plane."""
    from . import PlannerConfig

    config = PlannerConfig.load(args.config) if args.config else PlannerConfig()
    T_bc = _matrix(args.T_base_camera, "--T-base-camera")
    if T_bc is None:
        if args.config and _sets_key(args.config, "T_base_camera"):
            T_bc = np.asarray(config.T_base_camera)
        else:
            from . import demo, sim

            # The demo cell: the table in front of the robot, the camera above it looking down at 45 deg.
            T_bc = demo.T_BASE_TABLE @ np.linalg.inv(sim.default_T_camera_table())
    config.T_base_camera = T_bc
    # The table: z = 0 of the base frame (the robot stands on it), objects at --table-xy.
    T_base_table = np.eye(4)
    T_base_table[:2, 3] = args.table_xy
    T_camera_table = np.linalg.inv(T_bc) @ T_base_table
    n_cam = T_camera_table[:3, :3] @ np.array([0.0, 0.0, 1.0])
    config.table_plane = np.r_[n_cam, -n_cam @ T_camera_table[:3, 3]]
    return config, T_bc, T_camera_table


def _eval_workers(args, db, config) -> int:
    """Check --executor and the inputs before any work, set the Planner threads; the number of workers."""
    from . import Planner, batch

    workers = batch.check_executor(
        args.executor, args.workers, args.ray_address
    )  # a bad executor fails before any work
    if args.threads is not None:
        config.num_threads = args.threads
    elif args.executor != "serial":
        config.num_threads = 1  # one core per worker
    robot = _robot(args)
    if args.executor != "serial":
        # Bad inputs fail here, once, in words (not as a worker that died building its Planner).
        Planner(db, robot, config)
    return workers


def _eval_tasks(args, files: list[Path], truth_of: dict[str, str]) -> list[tuple]:
    """eval's batch tasks: (file index, path, true category, trial, yaw, sampling seed, picture?)."""
    # One task per trial (object and yaw). The random draws are made here, in the order of a serial
    # run, so that every executor plans the same clouds: per trial the yaw, then (a mesh sampled
    # over its whole surface) the sampling seed. A file that cannot be read uses its draws too, so
    # it does not shift the other objects' poses.
    rng = np.random.default_rng(args.seed)
    tasks = []
    for i, f in enumerate(files):
        sampled = not _is_cloud_file(f) and args.view != "partial"
        for trial in range(args.yaws):
            a = float(rng.uniform(0, 2 * np.pi))
            seed = int(rng.integers(1 << 31)) if sampled else None
            tasks.append((i, str(f), truth_of[f.parent.name], trial, a, seed, trial == 0 and not args.no_pictures))
    return tasks


def _eval_results(files, tasks, outcomes, truth_of, labels, out):
    """(confusion, grasps held, eval.json entry per object) of the outcomes; writes the pictures into `out`."""
    # Square over every category seen (template categories first), plus "unknown".
    col = {c: i for i, c in enumerate(labels)}
    confusion = np.zeros((len(labels), len(labels) + 1), dtype=int)
    held_total = 0
    results = []
    for i, f in enumerate(files):
        truth = truth_of[f.parent.name]
        entry = {"file": str(f), "object": f.name, "folder": f.parent.name, "category": truth, "trials": []}
        mine = [o for t, o in zip(tasks, outcomes) if t[0] == i]
        error = next((o["error"] for o in mine if "error" in o), None)
        if error is not None:  # one bad file must not end the evaluation
            entry["error"] = error
            results.append(entry)
            continue
        for o in mine:
            t = o["trial"]
            confusion[labels.index(truth), col.get(t["predicted"], len(labels))] += 1
            held_total += bool(t.get("physics", {}).get("held", False))
            entry["trials"].append(t)
            if o["picture"] is not None:
                pic = out / f"{f.parent.name}_{f.stem}.png"
                pic.write_bytes(o["picture"])
                entry["picture"] = str(pic)
        results.append(entry)
    return confusion, held_total, results


def _eval_report(args, root, out, T_bc, known, truth_of, labels, confusion, held_total, results) -> None:
    """Print eval's tables and rates; write eval.json, --json and confusion.png."""
    from . import report

    print()
    _print_object_table(results, args.physics)
    # Rows: the true categories of the objects; columns: the template categories and unknown.
    truths = [c for c in labels if c in set(truth_of.values())]
    table = np.array(
        [
            [confusion[labels.index(t), labels.index(c)] for c in known] + [confusion[labels.index(t), len(labels)]]
            for t in truths
        ],
        dtype=int,
    ).reshape(len(truths), -1)
    print("\nConfusion matrix (rows: true category, columns: recognised)")
    _print_table(["true \\ recognised", *known, "unknown"], [[t, *table[i].tolist()] for i, t in enumerate(truths)])
    trials = [x for e in results for x in e["trials"]]
    why = _failure_reasons(trials)
    correct = sum(x["correct"] for x in trials)
    executable = sum(x["executable"] for x in trials)
    n = max(1, len(trials))
    print(f"\naccuracy {100.0 * correct / n:.1f}%, executable {100.0 * executable / n:.1f}% over {len(trials)} trials")
    if args.physics:
        print(
            f"grasp success in physics {100.0 * held_total / n:.1f}% over {len(trials)} trials "
            f"(paper, real robot: 18.8/20 = 94%)"
        )
    summary = {
        "schema": "graspxfer.eval/1",
        "objects_folder": str(root),
        "templates": args.templates,
        "template_categories": known,
        "category_of_folder": truth_of,
        "view": args.view,
        "yaws": args.yaws,
        "seed": args.seed,
        "T_base_camera": np.asarray(T_bc).tolist(),
        "table_xy_m": list(args.table_xy),
        "confusion": {"rows": truths, "columns": known + ["unknown"], "counts": table.tolist()},
        "accuracy": correct / n,
        "executable_rate": executable / n,
        "failure_reasons": why,
        "objects": results,
    }
    if args.physics:
        summary["physics_success_rate"] = held_total / n
    _write_out(out / "eval.json", json.dumps(summary, indent=1) + "\n", "the results")
    if args.json:
        _write_json(args.json, _without_timings(summary))
    report.plot_confusion(out / "confusion.png", confusion, labels, title="graspxfer eval")
    print(f"report: {out / 'eval.json'}" + ("" if args.no_pictures else f" and pictures in {out}"), file=sys.stderr)


def _print_object_table(results: list, physics: bool) -> None:
    """Print eval's table of objects: recognised, executable (held in physics) and failures."""
    rows = []
    for e in results:
        tr = e["trials"]
        if "error" in e:
            rows.append([e["object"], e["category"], "error", "-"] + (["-"] if physics else []) + [e["error"][:60]])
            continue
        reasons = sorted({x["status"] for x in tr if not x["executable"]})
        row = [
            e["object"],
            e["category"],
            f"{sum(x['correct'] for x in tr)}/{len(tr)}",
            f"{sum(x['executable'] for x in tr)}/{len(tr)}",
            ", ".join(reasons) or "-",
        ]
        if physics:
            row.insert(4, f"{sum(x.get('physics', {}).get('held', False) for x in tr)}/{len(tr)}")
        rows.append(row)
    _print_table(
        ["object", "category", "recognised", "executable"] + (["held (physics)"] if physics else []) + ["failures"],
        rows,
    )


def _failure_reasons(trials: list) -> dict[str, dict]:
    """Print and return, per status of the failed trials, their number and the first one's reason."""
    why: dict[str, dict] = {}
    for x in trials:
        if not x["executable"]:
            w = why.setdefault(x["status"], {"trials": 0, "example": x["recognition_reason"] or x["reason"]})
            w["trials"] += 1
    if why:
        print("\nWhy plans failed (per status: trials, and the first one's reason)")
        _print_table(
            ["status", "trials", "example"],
            sorted(([k, v["trials"], v["example"][:110]] for k, v in why.items()), key=lambda r: -r[1]),
        )
    return why


class _EvalState:
    """An eval worker: its Planner (templates prepared once) and the last object file it read."""

    def __init__(self, planner, T_camera_table, T_base_camera, view, points, sim_options):
        self.planner, self.T_camera_table, self.T_base_camera = planner, T_camera_table, T_base_camera
        self.view, self.points, self.sim_options = view, points, sim_options
        self._path: Optional[str] = None
        self._object = None
        self._simulator = None

    def object(self, path: str):
        """(mesh or None, points, normals or None, T_table_object) of an object file, or the error
        string of one that cannot be read. The trials of one object usually follow each other: the
        last file read is kept."""
        if path != self._path:
            from . import Error, io

            self._path, self._simulator = path, None
            f = Path(path)
            try:
                if _is_cloud_file(f):
                    base, base_normals = _cloud_with_normals(path)
                    self._object = (None, base, base_normals, io.stable_pose(base))
                else:
                    mesh = io.read_mesh(path, io.default_mesh_scale(f))
                    self._object = (mesh, None, None, io.stable_pose(mesh))
            except (Error, ValueError, OSError) as e:
                self._object = f"{type(e).__name__}: {e}"
        return self._object

    def simulator(self, mesh):
        """The physics of the last mesh read (built on its first simulated grasp)."""
        if self._simulator is None:
            from . import sim

            self._simulator = sim.Simulator(
                (np.asarray(mesh.vertices), np.asarray(mesh.triangles)), self.planner.config.gripper, self.sim_options
            )
        return self._simulator


def _database_records(db) -> list:
    """A TemplateDatabase as plain picklable data (what a worker rebuilds it from, bit for bit)."""
    return [
        (
            t.category,
            t.name,
            np.asarray(t.cloud),
            np.asarray(t.normals),
            [(g.name, np.asarray(g.pose), float(g.width), list(g.tags)) for g in t.grasps],
        )
        for t in db.templates
    ]


def _robot_spec(args):
    """The robot as plain data: None for the built-in arm, else (URDF text, base, tip), so that the
    workers of a cluster need not have the file."""
    if not args.robot:
        return None
    return _read_small_file(args.robot, "robot URDF"), args.base, args.tip


def _eval_state(records, config_json, robot_spec, T_camera_table, T_base_camera, view, points, sim_options):
    """make_state of eval's batch: the Planner of one worker."""
    from . import Grasp, Planner, PlannerConfig, Robot, Template, TemplateDatabase

    db = TemplateDatabase([Template(c, n, p, q, [Grasp(*g) for g in gs]) for c, n, p, q, gs in records])
    robot = Robot.fanuc_lr_mate_200id_7l() if robot_spec is None else Robot.from_urdf_string(*robot_spec)
    planner = Planner(db, robot, PlannerConfig.from_json(config_json, "<eval config>"))
    return _EvalState(planner, T_camera_table, T_base_camera, view, points, sim_options)


def _eval_trial(state: _EvalState, task) -> dict:
    """run_task of eval's batch: one object at one yaw, planned (and its grasp executed in physics
    with a simulator). {"trial": the trial's record, "picture": PNG bytes or None}, or {"error": why
    the file cannot be read}."""
    from . import io, report, sim

    _, path, truth, trial, a, seed, picture = task
    obj = state.object(path)
    if isinstance(obj, str):
        return {"error": obj}
    mesh, base, base_normals, T_table_object = obj
    Rz = np.eye(4)
    Rz[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    T_tbl_obj = Rz @ T_table_object
    T_cam_obj = state.T_camera_table @ T_tbl_obj
    if mesh is not None and state.view == "partial":
        cloud, normals = sim.sense_mesh(mesh, T_tbl_obj, view="partial", T_camera_table=state.T_camera_table)
    else:
        if mesh is not None:
            p_obj, n_obj = io.mesh_cloud(mesh, state.points, seed)
        else:
            p_obj, n_obj = base, base_normals
        cloud = p_obj @ T_cam_obj[:3, :3].T + T_cam_obj[:3, 3]
        normals = None if n_obj is None else n_obj @ T_cam_obj[:3, :3].T
    cloud = np.ascontiguousarray(cloud)
    normals = None if normals is None else np.ascontiguousarray(normals)
    plan = state.planner.plan(cloud, normals)
    pred = plan.category
    t = {
        "trial": trial,
        "yaw_rad": a,
        "T_camera_object": T_cam_obj.tolist(),
        "points": int(len(cloud)),
        "predicted": pred,
        "correct": pred == truth,
        "status": plan.status,
        "executable": plan.ok(),
        "reason": "" if plan.ok() else plan.message,
        "recognition_reason": plan.recognition.reason,
        "grasp": plan.grasp.name if plan.ok() else None,
        "T_camera_grasp": np.asarray(plan.T_camera_grasp).tolist() if plan.ok() else None,
        "seconds": float(dict(plan.timings).get("total", 0.0)),
    }
    if state.sim_options is not None and mesh is not None and plan.ok():
        r = _eval_physics(state.simulator(mesh), T_tbl_obj, np.linalg.inv(state.T_camera_table), plan)
        t["physics"] = {"outcome": r.outcome, "held": bool(r.success), "message": r.message}
    png = None
    if picture:
        # Drawn here, sent back as bytes: the report folder is the caller's (on a cluster, another machine).
        import tempfile

        with tempfile.TemporaryDirectory(prefix="graspxfer-eval-") as tmp:
            pic = Path(tmp) / "plan.png"
            report.plot_plan(pic, plan, object_cloud=cloud, T_plot_camera=state.T_base_camera, views=("iso", "front"))
            png = pic.read_bytes()
    return {"trial": t, "picture": png}


def _without_timings(summary: dict) -> dict:
    """eval.json without what depends on the machine and the executor (each trial's seconds)."""
    objects = [
        dict(e, trials=[{k: v for k, v in t.items() if k != "seconds"} for t in e["trials"]])
        for e in summary["objects"]
    ]
    return dict(summary, objects=objects)
