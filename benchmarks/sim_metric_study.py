"""Which grasp-quality metric predicts whether a grasp holds? ROC AUC against simulated outcomes.

1. Demo grasps: every transferred candidate the planner produced (not only the chosen one) on the
   demo objects, full and partial views (seed 0), executed in graspxfer.sim on the object's true
   mesh at its true pose with the planner's GripperModel. AUC of isotropy (eq. 20), Ferrari-Canny
   epsilon, the antipodal score and of proposed combinations against "held" (outcome success); the
   candidates the quality stage rejects score -1 for every metric (the planner never picks them).
   Also the AUC among the grasps that reached the closing phase (outcome not "collision"), which
   isolates "does it hold" from "can it be approached".
   Each candidate is executed the way the planner would execute it were it ranked first: at the
   least-deviation orientation about its grasp axis (eq. 21) that the planner's own gripper
   collision check (table + object model) finds free, drawn back along the approach as the
   planner does; a candidate with no such orientation at its transferred pose. (`--as-transferred`
   simulates every candidate at its transferred pose instead: the fingertips of top-down grasps on
   flat parts then go into the table, which the planner never does.) The proposed
   "antipodal, executable" is the planner's decision rule as a score: the antipodal score of a
   candidate whose orientation search finds a collision-free pose, -1 otherwise.
2. ACRONYM mug (../shared/data/real/grasps/acronym_mug): its 2000 labelled Panda grasps executed in
   graspxfer.sim without a table (the object floats until grasped, as in ACRONYM's own simulation),
   the Panda placed at the grasp (no approach), its mass and friction from the file: agreement with
   ACRONYM's labels (accuracy, Cohen's kappa) and the metrics' AUC against both.

Prints wall time per simulated grasp. Run from the repository root:

    PYTHONPATH=python python benchmarks/sim_metric_study.py [--per-category 20] [--acronym 2000]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import graspxfer  # noqa: E402
from eval_acronym_quality import DATA, PANDA_OPENING, T_ACRONYM_OURS, load_obj, roc_auc, sample_surface  # noqa: E402
from graspxfer import Planner, Robot, demo, quality, sim  # noqa: E402
from graspxfer.sim import plans  # noqa: E402


def metrics_of(q, ok: bool, executable: bool = True) -> dict[str, float]:
    iso, eps, anti = (float(q.isotropy), float(q.epsilon), float(q.antipodal_score)) if ok else (-1.0, -1.0, -1.0)
    return {"isotropy": iso, "epsilon": eps, "antipodal": anti, "executable": 1.0 if executable else 0.0}


def executed_pose(candidate, config, scene):
    """The pose the planner would execute `candidate` at (camera frame), ignoring reachability
    (the simulated cell has no arm): the least-deviation collision-free orientation, backed off as
    the planner does; None when every orientation collides."""
    opts = config.orientation_search
    opts.T_grasp_tcp = np.linalg.inv(config.T_flange_grasp)
    r = graspxfer.orientation_search.search_orientations(
        [candidate.grasp], [1.0], config.T_base_camera, lambda T: np.zeros(6), scene, opts
    )
    return np.asarray(r.grasp.pose) if r.ok else None


HOLD_TERMS = ("gravity_lever", "axis_lever", "opening_margin", "patch_points", "robust")


def hold_terms(
    c,
    model: np.ndarray,
    normals: np.ndarray,
    evaluator,
    up: np.ndarray,
    max_opening: float,
    rng: np.random.Generator,
    n_perturb: int = 8,
    shift: float = 0.004,
    tilt: float = 0.08,
) -> dict[str, float]:
    """The terms that decide whether a parallel-jaw grasp holds (issue 24), on the completed model
    (camera frame; `up`: the table's normal). All are "higher is better".
    - gravity_lever: -(torque of gravity about the closing axis per unit weight) / the model's RMS
      radius: |y . (r x up)|, r from the grasp centre (contact midpoint) to the model's centroid.
      The pads resist this torque only by torsional friction.
    - axis_lever: -(distance from the centroid to the closing axis) / RMS radius (any orientation).
    - opening_margin: (max_opening - contact width) / max_opening.
    - patch_points: the fewer of the two sides' contact candidates (points near the axis), log.
    - robust: the fraction of `n_perturb` pose perturbations (shift m along the pad plane, tilt rad)
      that stay quality-ok (Dex-Net style robustness to the registration's uncertainty)."""
    q = c.quality
    T = np.asarray(c.grasp.pose)
    y = T[:3, 1]
    com = model.mean(axis=0)
    rms = float(np.sqrt(((model - com) ** 2).sum(1).mean()))
    centre = np.asarray(q.contacts).mean(axis=0) if q.ok else T[:3, 3]
    r = com - centre
    grav = abs(float(y @ np.cross(r, up)))
    off = float(np.linalg.norm(r - (r @ y) * y))
    out = {
        "gravity_lever": -grav / rms,
        "axis_lever": -off / rms,
        "opening_margin": (max_opening - float(q.width)) / max_opening if q.ok else -1.0,
        "patch_points": float(np.log1p(min(np.asarray(q.points_near_axis)))) if q.ok else -1.0,
    }
    poses = []
    for _ in range(n_perturb):
        d = rng.normal(size=3)
        d[1] = 0.0  # along the pad plane, not along the closing axis
        d *= shift / max(np.linalg.norm(d), 1e-12)
        w = rng.normal(size=3)
        w *= tilt / max(np.linalg.norm(w), 1e-12)
        K = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        th = np.linalg.norm(w)
        R = np.eye(3) + np.sin(th) / th * K + (1 - np.cos(th)) / th**2 * K @ K
        P = T.copy()
        P[:3, :3] = T[:3, :3] @ R
        P[:3, 3] = T[:3, 3] + T[:3, :3] @ d
        poses.append(graspxfer.Grasp(P, float(c.grasp.width)))
    out["robust"] = float(np.mean([x.ok for x in evaluator.evaluate(poses)])) if q.ok else -1.0
    return out


def combos(m: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The proposed combinations (rejected grasps stay at -1)."""
    rej = m["antipodal"] < 0
    out = dict(m)
    # Antipodal score, ties broken by epsilon (both in [0, 1]; epsilon scaled to stay a tie-breaker).
    out["antipodal+0.1*epsilon"] = np.where(rej, -1.0, m["antipodal"] + 0.1 * m["epsilon"])
    # Geometric mean of antipodal and isotropy: penalises grasps that are good by one measure only.
    out["sqrt(antipodal*isotropy)"] = np.where(
        rej, -1.0, np.sqrt(np.clip(m["antipodal"], 0, None) * np.clip(m["isotropy"], 0, None))
    )
    out["accepted (status ok)"] = np.where(rej, 0.0, 1.0)
    # The planner's decision rule: quality-accepted, then a collision-free orientation, best antipodal first.
    out["antipodal, executable"] = np.where(m["executable"] > 0, m["antipodal"], -1.0)
    if "gravity_lever" in m:
        ex = (m["executable"] > 0) & ~rej
        for k in HOLD_TERMS:
            out[f"{k}, executable"] = np.where(ex, m[k], -10.0)
        for a in (0.25, 0.5, 1.0):
            out[f"antipodal+{a}*grav, exec"] = np.where(ex, m["antipodal"] + a * m["gravity_lever"], -10.0)
            out[f"antipodal+{a}*axis, exec"] = np.where(ex, m["antipodal"] + a * m["axis_lever"], -10.0)
        out["antipodal*robust, exec"] = np.where(ex, m["antipodal"] * np.clip(m["robust"], 0, None), -10.0)
        out["antipodal+0.5*grav+0.5*margin, exec"] = np.where(
            ex, m["antipodal"] + 0.5 * m["gravity_lever"] + 0.5 * m["opening_margin"], -10.0
        )
        out["antipodal+0.5*grav+0.25*robust, exec"] = np.where(
            ex, m["antipodal"] + 0.5 * m["gravity_lever"] + 0.25 * m["robust"], -10.0
        )
    del out["executable"]
    return out


def auc_table(title: str, scores: dict[str, np.ndarray], label: np.ndarray, subsets: dict[str, np.ndarray]) -> None:
    print(f"\n{title}: {len(label)} grasps, {label.mean():.1%} held")
    names = list(subsets)
    print(f"  {'metric':<40}" + "".join(f"{n:>18}" for n in names))
    for k, v in scores.items():
        print(f"  {k:<40}" + "".join(f"{roc_auc(v[s], label[s]):>18.3f}" for s in subsets.values()))
    print(f"  {'(grasps, held)':<40}" + "".join(f"{f'{s.sum()}, {label[s].mean():.0%}':>18}" for s in subsets.values()))


def demo_study(
    per_category: int,
    views: list[str],
    as_transferred: bool = False,
    seed: int = 0,
    strict: bool = False,
    terms: bool = False,
    rows_out: str = "",
) -> None:
    rows, walls, chosen_rows = [], [], []
    t0 = time.perf_counter()
    for view in views:
        d = sim.make_demo(seed=seed, n_per_category=per_category, view=view)
        up = np.asarray(d.T_camera_table)[:3, 2]
        rng = np.random.default_rng(seed)
        db = demo.demo_database(d.templates)
        config = demo.demo_config(d.T_camera_table)
        planner = Planner(db, Robot.fanuc_lr_mate_200id_7l(), config)
        for obj in d.test_objects:
            plan = planner.plan(np.ascontiguousarray(obj.cloud), np.ascontiguousarray(obj.normals))
            if not plan.candidates:
                chosen_rows.append((view, obj.category, None))
                continue
            simulator = sim.Simulator(obj.mesh, config.gripper, sim.SimOptions.strict() if strict else sim.SimOptions())
            # The demo's measure (graspxfer demo --physics): the refined, chosen grasp.
            chosen_rows.append(
                (
                    view,
                    obj.category,
                    plans.simulate_plan(obj.mesh, obj.T_camera_object, d.T_camera_table, plan, simulator=simulator),
                )
            )
            model = np.asarray(plan.completion.points) if len(plan.completion.points) else np.asarray(obj.cloud)
            copt = config.collision
            copt.table_plane = config.table_plane
            scene = graspxfer.collision.CollisionScene(model, config.gripper, copt)
            if terms:
                mn = np.asarray(plan.completion.normals) if len(plan.completion.points) else np.asarray(obj.normals)
                qopt = config.quality
                qopt.max_opening = config.gripper.max_opening
                evaluator = quality.GraspEvaluator(model, mn, qopt)
            T_wo = plans.world_from_camera(d.T_camera_table, obj.T_camera_object)
            for i, c in enumerate(plan.candidates):
                w = float(c.grasp.width)
                if not (np.isfinite(w) and w > 0):
                    continue
                pose = None if as_transferred else executed_pose(c, config, scene)
                executable = as_transferred or pose is not None
                T = pose if pose is not None else np.asarray(c.grasp.pose)
                r = simulator.run(T_wo, plans.world_from_camera(d.T_camera_table, T), w)
                ok = c.rank_score >= 0
                extra = hold_terms(c, model, mn, evaluator, up, config.gripper.max_opening, rng) if terms else {}
                rows.append(
                    dict(
                        view=view,
                        category=obj.category,
                        obj=obj.name,
                        chosen=i == plan.chosen,
                        outcome=r.outcome,
                        held=r.success,
                        **metrics_of(c.quality, ok, executable),
                        **extra,
                    )
                )
                if r.sim_time > 1.0:  # ran the script (a table collision is found before any physics)
                    walls.append((r.wall_time, r.cpu_time))
        print(
            f"  {view}: {sum(r['view'] == view for r in rows)} candidates simulated "
            f"({time.perf_counter() - t0:.0f} s so far)",
            flush=True,
        )
    if rows_out:
        import json

        Path(rows_out).write_text(json.dumps(rows))
    label = np.array([r["held"] for r in rows], bool)
    keys = ("isotropy", "epsilon", "antipodal", "executable") + (HOLD_TERMS if terms else ())
    m = combos({k: np.array([r[k] for r in rows], float) for k in keys})
    view = np.array([r["view"] for r in rows])
    reached = np.array([r["outcome"] != "collision" for r in rows])
    subsets = {"all": np.ones(len(rows), bool), "reached closing": reached}
    for v in views:
        subsets[f"{v} view"] = view == v
    auc_table("Demo objects, every transferred candidate", m, label, subsets)
    print("  outcomes: " + ", ".join(f"{k} {v}" for k, v in sorted(Counter(r["outcome"] for r in rows).items())))
    chosen = np.array([r["chosen"] for r in rows], bool)
    for v in views:
        s = chosen & (view == v)
        print(f"  chosen grasps ({v} view): {label[s].sum()}/{s.sum()} held")
    for cat in sim.CATEGORIES:
        s = np.array([r["category"] == cat for r in rows])
        print(
            f"  {cat:<16} {s.sum():>4} candidates, {label[s].mean():.0%} held; AUC isotropy "
            f"{roc_auc(m['isotropy'][s], label[s]):.3f}, antipodal {roc_auc(m['antipodal'][s], label[s]):.3f}"
        )
    for v in views:
        print(
            f"\n  graspxfer demo --physics --view {v} (seed 0, {per_category} per category): the chosen, refined grasp"
        )
        h, t = plans.success_table(sim.CATEGORIES, [(c, r) for vv, c, r in chosen_rows if vv == v])
        print("  " + " | ".join(h))
        for row in t:
            print("  " + " | ".join(str(x) for x in row))
    # Top-1: the success of the candidate each metric ranks first, per object.
    obj_id = np.cumsum(
        [0]
        + [
            1 if (a["view"], a["category"], a["obj"]) != (b["view"], b["category"], b["obj"]) else 0
            for a, b in zip(rows[:-1], rows[1:])
        ]
    )
    for k, v in m.items():
        top = [int(np.flatnonzero(obj_id == o)[np.argmax(v[obj_id == o])]) for o in np.unique(obj_id)]
        print(f"  top-1 by {k:<40}: {label[top].mean():.1%} held over {len(top)} objects")
    wall, cpu = np.array(walls).reshape(-1, 2).T
    print(
        f"  per simulated grasp (those that ran past the approach check, {len(walls)}): CPU time median "
        f"{np.median(cpu):.3f} s, p90 {np.percentile(cpu, 90):.3f} s, max {np.max(cpu):.3f} s; wall time median "
        f"{np.median(wall):.3f} s, p90 {np.percentile(wall, 90):.3f} s (one thread; wall > CPU on a loaded machine)"
    )


def kappa(a: np.ndarray, b: np.ndarray) -> float:
    po = float((a == b).mean())
    pe = float(a.mean() * b.mean() + (1 - a.mean()) * (1 - b.mean()))
    return (po - pe) / (1 - pe) if pe < 1 else float("nan")


def acronym_study(n: int) -> None:
    try:
        import h5py
    except ImportError:
        print("\nACRONYM: skipped (pip install h5py)")
        return
    h5s = sorted(DATA.glob("*.h5")) if DATA.is_dir() else []
    objs = sorted(DATA.glob("*.obj")) if DATA.is_dir() else []
    if not h5s or not objs:
        print(f"\nACRONYM: skipped, data not found at {DATA}")
        return
    with h5py.File(h5s[0], "r") as f:
        T = f["grasps/transforms"][()]
        held = f["grasps/qualities/flex/object_in_gripper"][()].astype(bool)
        scale = float(f["object/scale"][()])
        mass = float(f["object/mass"][()])
        friction = float(f["object/friction"][()])
    verts, faces = load_obj(objs[0])
    verts = verts * scale
    # Franka Panda hand: opens to 0.08 m, 70 N continuous force, pads ~2 cm wide.
    panda = graspxfer.GripperModel()
    panda.max_opening, panda.clearance = PANDA_OPENING, 0.0
    panda.finger_width, panda.finger_thickness, panda.finger_length, panda.finger_tip = 0.02, 0.008, 0.045, 0.008
    panda.palm_size = np.array([0.06, 0.2, 0.058])
    opts = sim.SimOptions(table=False, backoff=0.0, mass=mass, friction=friction, grip_force=70.0)
    t0 = time.perf_counter()
    simulator = sim.Simulator((verts, faces), panda, opts)
    print(
        f"\nACRONYM mug: {len(T)} grasps, {held.mean():.1%} held in ACRONYM; mass {mass * 1e3:.1f} g, friction "
        f"{friction}; {len(simulator.decomposition.parts)} convex pieces ({time.perf_counter() - t0:.1f} s to build)"
    )
    idx = np.arange(len(T)) if n >= len(T) else np.random.default_rng(0).choice(len(T), n, replace=False)
    res, walls = [], []
    for k in idx:
        r = simulator.run(np.eye(4), T[k] @ T_ACRONYM_OURS, PANDA_OPENING)
        res.append(r)
        walls.append(r.cpu_time)
    ours = np.array([r.success for r in res])
    lab = held[idx]
    print(
        f"  graspxfer.sim held {ours.mean():.1%}; agreement with ACRONYM: accuracy {(ours == lab).mean():.3f}, "
        f"Cohen's kappa {kappa(ours, lab):.3f}"
    )
    print(
        f"  confusion (rows ACRONYM held/dropped, columns sim held/dropped): "
        f"[[{(lab & ours).sum()}, {(lab & ~ours).sum()}], [{(~lab & ours).sum()}, {(~lab & ~ours).sum()}]]"
    )
    print(
        "  sim outcomes | ACRONYM held: "
        + ", ".join(f"{k} {v}" for k, v in sorted(Counter(r.outcome for r, h in zip(res, lab) if h).items()))
    )
    print(
        "  sim outcomes | ACRONYM dropped: "
        + ", ".join(f"{k} {v}" for k, v in sorted(Counter(r.outcome for r, h in zip(res, lab) if not h).items()))
    )
    cloud, normals = sample_surface(verts, faces, 10000, 0)
    ev = quality.GraspEvaluator(cloud, normals, quality.QualityOptions(max_opening=PANDA_OPENING))
    q = ev.evaluate([graspxfer.Grasp(T[k] @ T_ACRONYM_OURS, PANDA_OPENING, name=str(k)) for k in idx])
    m = combos(
        {k: np.array([metrics_of(x, x.ok)[k] for x in q]) for k in ("isotropy", "epsilon", "antipodal", "executable")}
    )
    all_ = np.ones(len(idx), bool)
    auc_table("ACRONYM mug, metrics against graspxfer.sim's outcome", m, ours, {"all": all_})
    auc_table("ACRONYM mug, metrics against ACRONYM's labels", m, lab, {"all": all_})
    print(f"  CPU time per simulated grasp: median {np.median(walls):.3f} s, p90 {np.percentile(walls, 90):.3f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-category", type=int, default=20, help="demo objects per category and view")
    ap.add_argument("--views", default="full,partial")
    ap.add_argument("--acronym", type=int, default=2000, help="ACRONYM grasps to simulate (0: skip)")
    ap.add_argument(
        "--as-transferred",
        action="store_true",
        help="simulate each candidate at its transferred pose (no orientation search, no backoff)",
    )
    ap.add_argument("--seed", type=int, default=0, help="demo seed (0: the tuning part, 1: the evaluation part)")
    ap.add_argument("--strict", action="store_true", help="SimOptions.strict(): hold 1 s, shake about three axes, jerk")
    ap.add_argument(
        "--hold-terms",
        action="store_true",
        help="also the holding terms (gravity lever, axis lever, opening margin, patch, robustness)",
    )
    ap.add_argument("--rows-out", default="", help="write every simulated candidate's metrics and outcome (JSON)")
    args = ap.parse_args()
    if not sim.available():
        print("skipped: graspxfer.sim needs mujoco (pip install 'graspxfer[sim]')")
        return 0
    if args.per_category > 0:
        demo_study(
            args.per_category,
            [v for v in args.views.split(",") if v],
            args.as_transferred,
            args.seed,
            args.strict,
            args.hold_terms,
            args.rows_out,
        )
    if args.acronym > 0:
        acronym_study(args.acronym)
    return 0


if __name__ == "__main__":
    sys.exit(main())
