"""The whole arm's cost: one arm collision query per pose, and plan time with and without it.

On the built-in demo data (seed 0, full and partial view), every object is planned twice in this
one process, alternating, by a planner that checks the arm (PlannerConfig.arm.enabled, the
default) and by one that does not (the gripper only, as before issue 27): executable plans and the
median plan time of each, and their ratio. Then every joint configuration of the chosen plans'
pick paths (pre-grasp, approach, grasp, lift) is checked again with ArmScene.check against the
demo table: the median time per pose, from Python (binding included).

    PYTHONPATH=python python benchmarks/bench_arm.py [--per-category 20] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import graspxfer as gx
from graspxfer import sim
from graspxfer.demo import demo_config, demo_database


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--per-category", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    robot = gx.Robot.fanuc_lr_mate_200id_7l()
    poses = []
    for view in ("full", "partial"):
        d = sim.make_demo(seed=args.seed, n_per_category=args.per_category, view=view)
        db = demo_database(d.templates)
        planners = {}
        for enabled in (True, False):
            cfg = demo_config(d.T_camera_table)
            cfg.arm.enabled = enabled
            planners[enabled] = gx.Planner(db, robot, cfg)
        times = {True: [], False: []}
        ok = {True: 0, False: 0}
        with_path = 0
        blocked = 0
        for obj in d.test_objects:
            for enabled in (True, False):
                t0 = time.perf_counter()
                p = planners[enabled].plan(obj.cloud, obj.normals)
                times[enabled].append(time.perf_counter() - t0)
                ok[enabled] += p.ok()
                if enabled:
                    with_path += p.ok() and not p.trajectory.empty
                    blocked += sum(c.arm_collisions for c in p.orientation_search.candidates)
                    if p.ok():
                        poses += list(np.asarray(p.trajectory.positions))
        n = len(d.test_objects)
        on, off = np.median(times[True]) * 1e3, np.median(times[False]) * 1e3
        print(
            f"demo {view:7s} seed {args.seed}: executable with the arm {ok[True]}/{n} (every one with a "
            f"collision-free path: {with_path}/{ok[True]}), gripper only {ok[False]}/{n}; orientations the arm "
            f"refused {blocked}; median plan {on:.1f} ms vs {off:.1f} ms, ratio {on / off:.3f}"
        )
    cfg = demo_config(sim.default_T_camera_table())
    model = gx.arm.ArmModel(robot, cfg.gripper, cfg.T_flange_grasp, cfg.arm)
    scene = gx.arm.ArmScene(model, table_plane=np.array([0.0, 0.0, 1.0, 0.0]))
    per = []
    for _ in range(3):
        for q in poses:
            t0 = time.perf_counter()
            scene.check(q)
            per.append(time.perf_counter() - t0)
    print(
        f"arm collision query (table, self-collision, {len(model.links)} parts), {len(poses)} poses of the chosen "
        f"pick paths x 3: median {np.median(per) * 1e3:.4f} ms, p95 {np.percentile(per, 95) * 1e3:.4f} ms per pose"
    )


if __name__ == "__main__":
    main()
