"""Does the chosen grasp in clutter keep clear of the other objects? (issue 29, first step)

Scenes of three demo objects of random categories, touching ("touching" arrangement, one camera
view, seeds 0..N-1), planned by plan_scene twice: with PlannerConfig.avoid_other_objects (the
default: the gripper and the arm are checked against the other segmented objects) and without
(each object as if alone). For each chosen grasp, the gripper at the grasp and along its approach
is checked against the ground-truth points of the other objects: how many chosen grasps would run
into a neighbour.

    PYTHONPATH=python python benchmarks/bench_scene_clearance.py [--scenes 24]
"""

from __future__ import annotations

import argparse

import numpy as np

import graspxfer as gx
from graspxfer import sim
from graspxfer.demo import demo_config, demo_database


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", type=int, default=24)
    args = ap.parse_args()
    d = sim.make_demo(seed=0, n_per_category=1, view="partial")
    db = demo_database(d.templates)
    robot = gx.Robot.fanuc_lr_mate_200id_7l()
    cats = ["cup", "wrench", "pliers", "cable_adapter", "toy_manipulator", "toy_humanoid"]
    rng = np.random.default_rng(0)
    res = {True: [0, 0], False: [0, 0]}
    for s in range(args.scenes):
        three = [str(c) for c in rng.choice(cats, 3, replace=False)]
        sc = sim.scene_cloud(three, seed=s, view="partial", arrangement="touching")
        labels = np.asarray(sc.labels)
        for avoid in (False, True):
            cfg = demo_config(sc.T_camera_table)
            cfg.avoid_other_objects = avoid
            p = gx.Planner(db, robot, cfg).plan_scene(sc.cloud)
            if not p.ok():
                continue
            res[avoid][0] += 1
            best = p.chosen()
            mine = np.asarray(p.segmentation.objects[p.chosen_object].indices)
            own = np.bincount(labels[mine][labels[mine] >= 0]).argmax()  # the true object it mostly is
            others = np.asarray(sc.cloud)[(labels >= 0) & (labels != own)]
            check = gx.collision.CollisionScene(
                np.zeros((0, 3)), cfg.gripper, gx.collision.CollisionSceneOptions(), scene_points=others
            )
            res[avoid][1] += check.collides(
                np.asarray(best.T_camera_grasp), best.grasp.width, cfg.orientation_search.approach_distance
            )
    for avoid in (True, False):
        print(
            f"avoid_other_objects={avoid!s:5s}: {res[avoid][0]}/{args.scenes} scenes planned, chosen gripper "
            f"(at the grasp or on its approach) in another object's true points: {res[avoid][1]}"
        )


if __name__ == "__main__":
    main()
