"""Real objects seen by one camera: recognition and executable grasps, before and after the
one-view work (shape completion, visible-only scoring, local pose refinement).

The real meshes of ../shared/data/real/objects (skipped when absent) rest on the table in a
stable pose (the convex-hull face nearest the centre of mass), at a random yaw, and the demo's
sensor model (graspxfer.sim.sense_mesh, one camera, 5 mm voxels, 1 mm noise) sees them
from straight above or at 45 degrees. One template per category is the full-view scan of one of
the meshes; its grasps are the workshop tools' human grasps (GRASP_WRT_MESH) where there is one,
plus grasps taught automatically on the template mesh: antipodal pairs across the part, approached
from above in the template's resting pose, checked by ray casting (sim.check_antipodal).

Each object is planned with several configurations side by side, in one process:
  before      completion, pose refinement, visible-only scoring and the size check off (the
              previous behaviour)
  completion  completion on, refinement off
  refinement  refinement on, completion off
  no_table_rules  the library defaults without the approach check, the pad cover and the levelling
              near the table (orientation_search.approach_distance, orientation_search.min_pad_cover, level_near_table)
  no_fallback the library defaults without the pose-refinement fallback (pose_refinement.fallback)
  no_extra_starts  the library defaults without the extra non-rigid starts for bent instances
              (recognition.align.extra_starts 0)
  after       the library defaults (completion on, pose refinement off, its fallback on)
  no_sample_on_failure  the library defaults without sampled grasps (model-free, on the object's own
              cloud) where no transferred grasp is executable (PlannerConfig.sample_on_failure false)

    PYTHONPATH=python python benchmarks/eval_one_view.py [--poses 4] [--seed 0] [--only-templates]
        [--physics]

--untaught plans the objects of ../shared/data/real/untaught (no taught category) the same way, with
the library defaults: per object how many views were called unknown, how many got an executable
sampled grasp (graspxfer's model-free grasps, GraspPlan.source "sampled") and, with --physics, how
many of those held in graspxfer.sim; and the sampling stage's median time.

--strict runs that physics with SimOptions.strict() (1 s hold; shake about world x, y and the approach
axis; a 20 mm vertical jerk) and prints held-after-shake and lifted apart, per split part (tune/eval:
eval_open_set.split(), every other file in sorted order). The plans with the category right are the
main count; the last column also simulates the executable plans of a wrong category (a part no
template explains gets a sampled grasp) and counts the trials held whatever the plan called it.

--physics replays every executable plan of the "no_table_rules", "no_fallback", "no_extra_starts", "after"
and "no_sample_on_failure" configurations in graspxfer.sim (when it is installed) and prints the lift success per object ("lifted k/m": held / simulated) and overall.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np

import graspxfer as gx
from graspxfer import sim
from graspxfer.demo import demo_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from eval_real_objects import REAL, human_grasp, read_mesh  # noqa: E402  (the real objects; GRASP_WRT_MESH)

#: category -> the template mesh (the issue's template objects).
TEMPLATES = {
    "cups": "cups/ycb_065-a_cups.obj",
    "wrenches": "wrenches/workshop_adjustable_wrench_mesh_mm.ply",
    "pliers": "pliers/workshop_pliers_mesh_mm.ply",
    "clamps": "clamps/ycb_050_medium_clamp.obj",
}


def stable_pose(mesh: gx.io.Mesh) -> np.ndarray:
    """T_table_mesh resting on the convex-hull face nearest the centre of mass, centred on the
    table origin (x, y) with its lowest point on the table (z = 0)."""
    from scipy.spatial import ConvexHull

    v = mesh.vertices
    tri = v[mesh.faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    com = (tri.mean(axis=1) * area[:, None]).sum(0) / area.sum()  # surface centroid (meshes are not watertight)
    hull = ConvexHull(v)
    best, down = np.inf, np.array([0, 0, -1.0])
    for eq in hull.equations:  # n . x + d = 0, n outward
        n, d = eq[:3], eq[3]
        dist = -(n @ com + d)
        if dist < best:
            best, down = dist, n
    # Rotate so that `down` points along -z.
    z = -down / np.linalg.norm(down)
    x = np.cross([0, 1.0, 0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0, 0], z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z]).T  # rows: new axes in mesh coordinates
    p = v @ R.T
    t = np.array([-(p[:, 0].min() + p[:, 0].max()) / 2, -(p[:, 1].min() + p[:, 1].max()) / 2, -p[:, 2].min()])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def rot_z(a: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    return T


def camera(elevation_deg: float, azimuth: float, target: np.ndarray, distance: float = 0.6) -> np.ndarray:
    """T_camera_table of a camera looking at target from the given elevation."""
    e = np.deg2rad(elevation_deg)
    d = np.array([np.cos(e) * np.cos(azimuth), np.cos(e) * np.sin(azimuth), np.sin(e)])
    eye = target + distance * d
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0, 0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = eye
    return np.linalg.inv(T)


def one_view(mesh: gx.io.Mesh, T_rest: np.ndarray, k: int, rng: np.random.Generator):
    """Trial k of a mesh resting in T_rest: a random yaw on the table and one camera, from above (even
    k) or at 45 degrees (odd k), at a random azimuth. (T_table_mesh, T_camera_table, cloud, normals)."""
    elevation = 90.0 if k % 2 == 0 else 45.0
    T_table_mesh = rot_z(rng.uniform(0, 2 * np.pi)) @ T_rest
    T_ct = camera(elevation, rng.uniform(0, 2 * np.pi), np.array([0, 0, 0.02]))
    cloud, normals = sim.sense_mesh(
        mesh, T_table_mesh, view="partial", T_camera_table=T_ct, seed=int(rng.integers(1 << 31))
    )
    return T_table_mesh, T_ct, cloud, normals


def auto_grasps(
    mesh: gx.io.Mesh, rng: np.random.Generator, count: int = 6, max_width: float = 0.085
) -> list[np.ndarray]:
    """Antipodal top-down grasps across the part (mesh resting frame: z up), spread over it."""
    tri = mesh.vertices[mesh.faces]
    area = mesh.face_areas
    fn = mesh.face_normals
    k = rng.choice(len(area), size=600, p=area / area.sum())
    u, w = rng.random(600), rng.random(600)
    flip = u + w > 1
    u[flip], w[flip] = 1 - u[flip], 1 - w[flip]
    pts = tri[k, 0] + u[:, None] * (tri[k, 1] - tri[k, 0]) + w[:, None] * (tri[k, 2] - tri[k, 0])
    nrm = fn[k]
    side = np.abs(nrm[:, 2]) < 0.5  # side walls: the jaws close horizontally
    pts, nrm = pts[side], nrm[side]
    t, _ = sim.ray_cast(mesh, pts - 1e-4 * nrm, -nrm)
    ok = np.isfinite(t) & (t > 0.001) & (t < max_width - 0.012)
    cands = []
    for p, n, d in zip(pts[ok], nrm[ok], t[ok]):
        y = -n.copy()
        y[2] = 0.0
        y /= np.linalg.norm(y)
        centre = p + 0.5 * d * (-n)
        z = np.array([0, 0, -1.0])
        x = np.cross(y, z)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, y, z])
        T[:3, 3] = centre
        width = min(d + 0.012, max_width)
        chk = sim.check_antipodal(mesh, T, width)
        if chk.ok:
            cands.append((T, width, float(np.max(chk.normal_angles))))
    cands.sort(key=lambda c: c[2])
    chosen: list[tuple[np.ndarray, float]] = []
    for T, width, _ in cands:  # best antipodal first, at least 1.5 cm apart
        if all(np.linalg.norm(T[:3, 3] - c[0][:3, 3]) > 0.015 for c in chosen):
            chosen.append((T, width))
        if len(chosen) >= count:
            break
    return chosen


def build_database(rng: np.random.Generator) -> tuple[gx.TemplateDatabase, dict[str, gx.io.Mesh]]:
    db = gx.TemplateDatabase()
    meshes = {}
    for cat, rel in TEMPLATES.items():
        path = REAL / rel
        mesh = read_mesh(path)
        T_rest = stable_pose(mesh)
        # numpy's product, as when these numbers were measured (io.Mesh.transformed differs in the last bit)
        rest = gx.io.Mesh(mesh.vertices @ T_rest[:3, :3].T + T_rest[:3, 3], mesh.triangles)
        cloud, normals = sim.sense_mesh(rest, np.eye(4), view="full", seed=int(rng.integers(1 << 31)))
        # sense_mesh returns the camera frame of its default camera: back to the table frame.
        T_table_cam = np.linalg.inv(sim.default_T_camera_table())
        cloud = cloud @ T_table_cam[:3, :3].T + T_table_cam[:3, 3]
        normals = normals @ T_table_cam[:3, :3].T
        centre = cloud.mean(axis=0)
        grasps = []
        G = human_grasp(path)
        if G is not None:
            Gt = T_rest @ G
            Gt[:3, 3] -= centre
            grasps.append(gx.Grasp("human", Gt, 0.05, ["source: GRASP_WRT_MESH"]))
        for i, (T, width) in enumerate(auto_grasps(rest, rng)):
            T = T.copy()
            T[:3, 3] -= centre
            grasps.append(gx.Grasp(f"auto{i}", T, width, ["source: auto-taught antipodal"]))
        db.add(gx.Template(cat, path.stem, np.ascontiguousarray(cloud - centre), np.ascontiguousarray(normals), grasps))
        meshes[rel] = mesh
        print(f"template {cat:9s} {path.name:45s} {len(cloud)} points, {len(grasps)} grasps", flush=True)
    return db, meshes


NAMES = (
    "before",
    "completion",
    "refinement",
    "no_table_rules",
    "no_fallback",
    "no_extra_starts",
    "after",
    "no_sample_on_failure",
)
#: configurations whose plans --physics replays
PHYSICS = ("no_table_rules", "no_fallback", "no_extra_starts", "after", "no_sample_on_failure")


def configs(T_camera_table: np.ndarray) -> dict[str, gx.PlannerConfig]:
    out = {}
    for name in NAMES:
        c = demo_config(T_camera_table)
        if name == "no_table_rules":  # the defaults without the approach check, pad cover and levelling
            c.orientation_search.approach_distance = 0.0
            c.orientation_search.min_pad_cover = 0.0
            c.level_near_table = 0.0
        if name in ("before", "refinement"):
            c.completion.enabled = False
        if name in ("before", "completion"):
            c.pose_refinement.enabled = False
        if name in ("before", "no_extra_starts"):
            c.recognition.align.extra_starts = 0
        if name in ("before", "completion", "no_fallback"):
            c.pose_refinement.fallback = False
        if name in ("before", "no_sample_on_failure"):  # no grasp where no transferred one is executable
            c.sample_on_failure = False
        if name == "before":  # no rigid-coverage floor
            c.recognition.min_rigid_coverage = 0.0
        if name == "before":
            c.recognition.visible_only = False
            c.recognition.max_size_ratio = 0.0
            c.min_object_points = 20
        out[name] = c
    return out


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=4, help="poses per object (alternating above / 45 degrees)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only-templates", action="store_true", help="only the template objects themselves")
    ap.add_argument("--physics", action="store_true", help="replay the 'after' plans in graspxfer.sim")
    ap.add_argument("--untaught", action="store_true", help="the untaught objects instead (see above)")
    ap.add_argument(
        "--strict",
        action="store_true",
        help="physics with SimOptions.strict() (1 s hold, shake about x, y and the approach, 20 mm jerk)",
    )
    args = ap.parse_args(argv)
    if not REAL.is_dir():
        print(f"skipped: {REAL} is absent")
        return 0
    rng = np.random.default_rng(args.seed)
    db, _ = build_database(rng)
    robot = gx.Robot.fanuc_lr_mate_200id_7l()
    if args.untaught:
        return untaught(args, db, robot, rng)
    files = sorted(p for p in REAL.glob("*/*") if p.suffix in (".obj", ".ply") and not p.name.endswith("_points_m.ply"))
    if args.only_templates:
        files = [REAL / rel for rel in TEMPLATES.values()]
    names = NAMES
    totals = {n: [0, 0, 0] for n in names}  # right category, executable (and right), trials
    if args.physics and not sim.available():  # the physics extra is optional
        print("physics skipped: MuJoCo is not installed (pip install 'graspxfer[sim]')")
        args.physics = False
    lifts = {n: [0, 0] for n in PHYSICS}
    lifted_only = {n: 0 for n in PHYSICS}  # held after the lift and hold (before the shake)
    # The tuning / evaluation split of eval_open_set.split(): every other file in sorted order.
    part_of = {str(f): ("tune" if i % 2 == 0 else "eval") for i, f in enumerate(files)}
    parts = {n: {"tune": [0, 0, 0], "eval": [0, 0, 0]} for n in PHYSICS}  # held, simulated, trials
    any_category = {n: {"tune": 0, "eval": 0} for n in PHYSICS}  # held with the category right or not
    sim_options = sim.SimOptions.strict() if args.strict else None
    rows = []
    for path in files:
        cat = path.parent.name
        mesh = read_mesh(path)
        T_rest = stable_pose(mesh)
        row = {n: [0, 0] for n in names}
        held = {n: [0, 0] for n in PHYSICS}  # lifted in physics, simulated (plans with the category right)
        t0 = time.perf_counter()
        for k in range(args.poses):
            T_table_mesh, T_ct, cloud, normals = one_view(mesh, T_rest, k, rng)
            for n, config in configs(T_ct).items():
                planner = gx.Planner(db, robot, config)
                plan = planner.plan(np.ascontiguousarray(cloud), np.ascontiguousarray(normals))
                right = plan.category == cat
                row[n][0] += right
                row[n][1] += right and plan.ok()
                if n in PHYSICS and args.physics and plan.ok():
                    from graspxfer import sim as gsim

                    T_world_object = T_table_mesh
                    T_world_grasp = np.linalg.inv(T_ct) @ plan.T_camera_grasp
                    r = gsim.simulate_grasp(
                        mesh, T_world_object, T_world_grasp, plan.grasp.width, config.gripper, sim_options
                    )
                    # What the cell sees: the part held, whatever the plan called it.
                    any_category[n][part_of[str(path)]] += bool(r.success)
                    if not right:
                        continue
                    held[n][0] += bool(r.success)
                    held[n][1] += 1
                    lifted_only[n] += bool(r.lifted)
                    parts[n][part_of[str(path)]][0] += bool(r.success)
                    parts[n][part_of[str(path)]][1] += 1
        for n in names:
            totals[n][0] += row[n][0]
            totals[n][1] += row[n][1]
            totals[n][2] += args.poses
        for n in PHYSICS:
            parts[n][part_of[str(path)]][2] += args.poses
        rows.append((str(path.relative_to(REAL)), row))
        physics = "".join(f"  {n} lifted {held[n][0]}/{held[n][1]}" for n in PHYSICS) if args.physics else ""
        for n in PHYSICS:
            lifts[n][0] += held[n][0]
            lifts[n][1] += held[n][1]
        print(
            f"{str(path.relative_to(REAL)):50s} "
            + "  ".join(f"{n} {row[n][1]}/{args.poses}" for n in names)
            + physics
            + f"  ({time.perf_counter() - t0:.1f} s)",
            flush=True,
        )
    print("\nexecutable with the category right (one camera, above and 45 degrees):")
    for n in names:
        r, e, t = totals[n]
        print(f"  {n:11s} category {r}/{t} = {100.0 * r / t:5.1f} %   executable {e}/{t} = {100.0 * e / t:5.1f} %")
    protocol = "strict (SimOptions.strict())" if args.strict else "default SimOptions"
    for n in PHYSICS if args.physics else ():
        k, m = lifts[n]
        print(
            f"physics ({n}, {protocol}): {k}/{m} executable plans held after the shake = {100.0 * k / max(1, m):.1f} %"
            f" (lifted {lifted_only[n]}/{m}); of all trials {k}/{totals[n][2]} = {100.0 * k / max(1, totals[n][2]):.1f} %;"
            + "".join(
                f"  {p}: held {parts[n][p][0]}/{parts[n][p][1]}, of trials {parts[n][p][0]}/{parts[n][p][2]}"
                for p in ("tune", "eval")
            )
            + "; held whatever the category (a wrong one with a sampled grasp included):"
            + "".join(f"  {p} {any_category[n][p]}/{parts[n][p][2]}" for p in ("tune", "eval"))
        )
    return 0


def untaught(args, db: gx.TemplateDatabase, robot: gx.Robot, rng: np.random.Generator) -> int:
    """The untaught objects, one view each pose, library defaults: unknown rate, sampled grasps, physics."""
    folder = REAL.parent / "untaught"
    if not folder.is_dir():
        print(f"skipped: {folder} is absent")
        return 0
    physics = args.physics and sim.available()
    if args.physics and not physics:
        print("physics skipped: MuJoCo is not installed (pip install 'graspxfer[sim]')")
    sim_options = sim.SimOptions.strict() if args.strict and physics else None
    totals = {"unknown": 0, "sampled": 0, "executable": 0, "held": 0, "simulated": 0, "held_sampled": 0, "trials": 0}
    sampling_ms = []
    for path in sorted(folder.glob("*.obj")):
        mesh = read_mesh(path)
        T_rest = stable_pose(mesh)
        row = {"unknown": 0, "sampled": 0, "executable": 0, "held": 0, "simulated": 0, "held_sampled": 0}
        fails = []
        for k in range(args.poses):
            T_table_mesh, T_ct, cloud, normals = one_view(mesh, T_rest, k, rng)
            config = demo_config(T_ct)
            plan = gx.Planner(db, robot, config).plan(np.ascontiguousarray(cloud), np.ascontiguousarray(normals))
            row["unknown"] += plan.category == "unknown"
            row["sampled"] += plan.ok() and plan.source == "sampled"
            row["executable"] += plan.ok()
            if plan.source == "sampled":
                sampling_ms.append(1000.0 * plan.seconds("sampling"))
            if not plan.ok():
                fails.append(plan.status)
            if physics and plan.ok():
                T_world_grasp = np.linalg.inv(T_ct) @ plan.T_camera_grasp
                r = sim.simulate_grasp(mesh, T_table_mesh, T_world_grasp, plan.grasp.width, config.gripper, sim_options)
                row["held"] += bool(r.success)
                row["held_sampled"] += bool(r.success) and plan.source == "sampled"
                row["simulated"] += 1
        for key in row:
            totals[key] += row[key]
        totals["trials"] += args.poses
        held = (
            f"  held {row['held']}/{row['simulated']} (sampled {row['held_sampled']}/{row['sampled']})"
            if physics
            else ""
        )
        print(
            f"{path.name:36s} unknown {row['unknown']}/{args.poses}  sampled executable {row['sampled']}/{args.poses}  "
            f"any executable {row['executable']}/{args.poses}{held}  {' '.join(sorted(set(fails)))}",
            flush=True,
        )
    n = max(1, totals["trials"])
    print(
        f"\nuntaught, one view: called unknown {totals['unknown']}/{n} = {100.0 * totals['unknown'] / n:.1f} %, "
        f"executable sampled grasp {totals['sampled']}/{n} = {100.0 * totals['sampled'] / n:.1f} %, "
        f"executable (any) {totals['executable']}/{n} = {100.0 * totals['executable'] / n:.1f} %"
    )
    if sampling_ms:
        print(f"sampling stage: median {np.median(sampling_ms):.1f} ms per object (max {np.max(sampling_ms):.1f})")
    if physics:
        m = max(1, totals["simulated"])
        print(
            f"physics ({'strict (SimOptions.strict())' if sim_options is not None else 'default SimOptions'}): "
            f"{totals['held']}/{totals['simulated']} executable plans held = {100.0 * totals['held'] / m:.1f} %; "
            f"of all trials {totals['held']}/{n} = {100.0 * totals['held'] / n:.1f} %; sampled plans held "
            f"{totals['held_sampled']}/{totals['sampled']}, transferred {totals['held'] - totals['held_sampled']}/"
            f"{totals['simulated'] - totals['sampled']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
