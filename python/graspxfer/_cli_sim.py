"""graspxfer simulate, and the physics (graspxfer.sim) options that demo --physics and
eval --physics share with it. Split from cli.py."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ._cli_common import CliError, _matrix, _read_small_text, add_subcommand


def add_parser(sub) -> None:
    """Adds ``graspxfer simulate`` to `sub`: the mesh and its pose, the plan, the config and the physics options."""
    si = add_subcommand(sub, "simulate", run, help="replay a plan's chosen grasp in physics (graspxfer.sim)")
    si.add_argument("--mesh", required=True, help="the object's mesh (.ply/.obj; *_mm files are scaled by 0.001)")
    si.add_argument("--plan", required=True, help="plan JSON written by graspxfer plan")
    si.add_argument(
        "--T-camera-object",
        help="the mesh's pose in the camera frame (default identity: the mesh is "
        "in the camera frame, as the cloud was)",
    )
    si.add_argument(
        "--scale", type=float, default=None, help="mesh unit in metres (default: 0.001 for *_mm files, else 1)"
    )
    si.add_argument("--config", help="planner config whose gripper to use (default: the default GripperModel)")
    si.add_argument("--no-table", action="store_true", help="no table: the object floats until grasped")
    si.add_argument(
        "--picture", help="write a PNG strip of the phases (needs MuJoCo's offscreen renderer; skipped if absent)"
    )
    si.add_argument("--json", action="store_true", help="print the SimResult as JSON")
    _sim_args(si)


def run(args) -> int:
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
        print(
            f"lift height {1e3 * r.lift_height:.1f} mm, slip {1e3 * r.slip:.1f} mm, opening {1e3 * r.opening:.1f} mm, "
            f"mass {r.mass:.3f} kg, {r.sim_time:.2f} s simulated in {r.wall_time:.2f} s"
        )
    return 0 if r.success else 1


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
    s.add_argument(
        "--grip-force",
        type=float,
        default=None,
        metavar="N",
        help="finger force limit in N (default 100, a 2F-85 class gripper)",
    )
    s.add_argument("--friction", type=float, default=None, help="friction coefficient of every contact (default 0.8)")
    s.add_argument("--density", type=float, default=None, metavar="KG_M3", help="object density (default 1000 kg/m^3)")
    s.add_argument(
        "--decomposition",
        choices=["auto", "coacd", "grid", "hull"],
        default=None,
        help="convex decomposition of concave meshes (default auto: convex parts as they are, the rest by grid)",
    )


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
        raise CliError(
            f"{path}: the plan has no chosen grasp (status {data.get('status') if isinstance(data, dict) else None!r})"
        )
    T_cg = np.asarray(chosen["T_camera_grasp"], float)
    T_bg = np.asarray(chosen.get("T_base_grasp", chosen["T_camera_grasp"]), float)
    # width_m since plan schema 2; plans written before it say "width".
    width = chosen.get("width_m", chosen.get("width"))
    if width is None:
        raise CliError(f"{path}: the chosen grasp has no width_m")
    return T_cg, T_bg, float(width)
