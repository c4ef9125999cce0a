"""graspxfer teach: build or extend a template database from an object (cloud or mesh) and the
grasps taught on it (poses, or joint angles through the arm's kinematics). Split from cli.py."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._cli_common import (
    CliError,
    _matrix,
    _object_input,
    _read_small_text,
    _robot,
    add_mesh_args,
    add_robot_args,
    add_subcommand,
)


def add_parser(sub) -> None:
    """Adds ``graspxfer teach`` to `sub`: the object (cloud or mesh), its taught grasps, the database and the arm."""
    t = add_subcommand(
        sub, "teach", run, help="build or extend a template database from a cloud or mesh and taught grasps"
    )
    t.add_argument("--cloud", help="object cloud (.pcd/.ply), camera frame; its normals are used when it has them")
    add_mesh_args(t, "the object")
    t.add_argument("--grasps", required=True, help="JSON list of {name, pose (4x4) | joints (rad), width (m), tags}")
    t.add_argument("--category", required=True)
    t.add_argument("--name", required=True, help="template name (unique in the database)")
    t.add_argument("--templates", required=True, help="template database folder (created if missing)")
    t.add_argument("--frame", choices=["camera", "base"], default="camera", help="frame of the grasp poses")
    t.add_argument("--T-base-camera", help="camera pose in the robot base frame (16 numbers or a file)")
    t.add_argument(
        "--T-flange-grasp", help="grasp centre in the tip frame for joint-angle grasps (default 0.15 m along z)"
    )
    t.add_argument("--replace", action="store_true", help="replace a template of the same name")
    add_robot_args(t)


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
            raise CliError(
                f"{path}: grasp {k}: expected an object {{name, pose | joints, width, tags}}, "
                f"got {type(g).__name__} {json.dumps(g)[:40]}"
            )
    return items, Grasp


def run(args) -> int:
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
    print(
        f"taught '{args.name}' ({args.category}): {len(cloud)} points "
        f"({'normals from the ' + ('mesh' if args.mesh else 'file') if normals is not None else 'normals estimated'}), "
        f"{len(grasps)} grasps -> {db_dir} ({len(db)} templates)"
    )
    return 0
