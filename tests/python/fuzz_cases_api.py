"""The API-misuse cases of the fuzz suite (fuzzing.py): bad arguments and hostile folder
contents given straight to the library's calls, one named case at a time.

LostFile lives here, not in fuzzing.py, because the worker runs fuzzing.py as __main__: a class
defined there and imported back from here would be a second, different class and escape the
driver's `except LostFile`.
"""

from __future__ import annotations

import json
import os
import random
from pathlib import Path

from fuzz_cases_seeds import MANIFEST, _box_cloud, _normals_of

API_CASES = [
    "canonical_huge",
    "template_huge",
    "template_nan",
    "template_coincident",
    "template_complex",
    "evaluate_huge",
    "evaluate_bad_normals",
    "evaluate_zero_normals",
    "recognize_huge",
    "read_fifo",
    "read_missing",
    "read_dir",
    "read_nonutf8_name",
    "config_nonutf8_name",
    "urdf_cycle",
    "urdf_two_parents",
    "urdf_nested",
    "plan_huge",
    "plan_bad_normals",
    "align_huge",
    "template_object_array",
    "db_symlink_out",
    "db_save_user_files",
    "db_killed_save",
    "db_roundtrip",
    "depth_huge",
    "depth_bad_K",
    "depth_bad_scale",
    "depth_pickle_exploit",
    "depth_rgb_shape",
    "scene_huge",
    "grasps_not_grasps",
]


def _api_case(name: str, work: Path, rng: random.Random) -> None:
    """Runs one bad API call; raises what the library raises."""
    import numpy as np

    import graspxfer
    from graspxfer import io

    g = np.random.default_rng(rng.randrange(2**32))
    cloud = _box_cloud(60, g)
    big = rng.choice([1e300, 1e40, 1e20, 3.5e38, 1e10])
    grasp = graspxfer.Grasp(np.eye(4), 0.05, "g")
    K = np.array([[50.0, 0, 4], [0, 50.0, 3], [0, 0, 1]])
    if name == "depth_huge":
        # a view, no memory: the shape must be refused before anything is allocated
        io.cloud_from_depth(np.broadcast_to(np.float32(1.0), (rng.choice([9000, 20000, 1 << 20]), 9000)), K)
    elif name == "depth_bad_K":
        bad = K.copy()
        bad[rng.choice([(0, 0), (1, 1), (2, 2), (1, 0), (0, 2)])] = rng.choice(
            [0.0, -1.0, float("nan"), float("inf"), 1e300]
        )
        io.cloud_from_depth(np.ones((6, 8)), bad)
    elif name == "depth_bad_scale":
        io.cloud_from_depth(np.ones((6, 8)), K, rng.choice([0.0, -0.001, float("nan"), float("inf")]))
    elif name == "depth_pickle_exploit":

        class Exploit:
            def __reduce__(self):
                return (os.system, ("touch " + str(work / "pwned"),))

        p = work / "frame.npy"
        np.save(p, np.array({"depth": Exploit()}, dtype=object), allow_pickle=True)
        try:
            io.read_depth_frame(p, K)
        finally:
            if (work / "pwned").exists():
                raise AssertionError("a pickled frame ran code")
    elif name == "depth_rgb_shape":
        io.cloud_from_depth(
            np.ones((6, 8)), K, rgb=np.zeros(rng.choice([(8, 6, 3), (6, 8), (48, 4), (6, 8, 3, 1)]), np.uint8)
        )
    elif name == "canonical_huge":
        graspxfer.recognition.canonical_form(cloud * big, 50)
    elif name == "template_huge":
        graspxfer.Template("c", "n", cloud * big)
    elif name == "template_nan":
        c = cloud.copy()
        c[rng.randrange(60), rng.randrange(3)] = rng.choice([np.nan, np.inf])
        graspxfer.Template("c", "n", c)
    elif name == "template_coincident":
        t = graspxfer.Template("c", "n", np.tile(cloud[:1], (30, 1)) + rng.choice([0.0, 1e-12, 1e-9]))
        db = graspxfer.TemplateDatabase([t])
        db.save(work / "db")
        graspxfer.TemplateDatabase.load(work / "db")
    elif name == "template_complex":
        graspxfer.Template("c", "n", cloud.astype(complex) + 1j)
    elif name == "template_object_array":
        graspxfer.Template("c", "n", np.array([["a", "b", "c"]] * 30, dtype=object))
    elif name in ("evaluate_huge", "evaluate_bad_normals", "evaluate_zero_normals"):
        n = _normals_of(cloud)
        c = cloud
        if name == "evaluate_huge":
            c = cloud * big
        elif name == "evaluate_bad_normals":
            n = n * rng.choice([2.0, np.nan, 1e300, -3.0])
        else:
            n = n * 0.0
        graspxfer.quality.evaluate_grasps(c, n, [grasp])
    elif name == "recognize_huge":
        t = graspxfer.Template("c", "n", cloud)
        graspxfer.recognition.recognize(cloud * big, graspxfer.TemplateDatabase([t]))
    elif name == "align_huge":
        graspxfer.recognition.align(cloud, cloud * big)
    elif name in ("plan_huge", "plan_bad_normals"):
        t = graspxfer.Template("c", "n", cloud, None, [grasp])
        cfg = graspxfer.PlannerConfig()
        planner = graspxfer.Planner(graspxfer.TemplateDatabase([t]), graspxfer.Robot.fanuc_lr_mate_200id_7l(), cfg)
        if name == "plan_huge":
            planner.plan(cloud * big)
        else:
            planner.plan(cloud, _normals_of(cloud) * rng.choice([2.0, np.nan, 0.0]))
    elif name == "scene_huge":
        # a scene with missing returns and one finite point beyond float range (PCL asserted on it)
        scene = np.vstack([cloud, np.full((5, 3), np.nan), cloud[:1] * big])
        step = rng.choice(["segment", "lccp", "voxel_grid", "remove_outliers", "plan_scene"])
        if step == "segment":
            graspxfer.perception.segment(scene)
        elif step == "lccp":
            graspxfer.perception.lccp(scene, 0.005, graspxfer.perception.SegmentationConfig())
        elif step == "voxel_grid":
            graspxfer.perception.voxel_grid(scene, 0.01)
        elif step == "remove_outliers":
            graspxfer.perception.remove_outliers(scene, 8, 1.0)
        else:
            t = graspxfer.Template("c", "n", cloud, None, [grasp])
            planner = graspxfer.Planner(graspxfer.TemplateDatabase([t]), graspxfer.Robot.fanuc_lr_mate_200id_7l())
            planner.plan_scene(scene)
    elif name == "grasps_not_grasps":
        graspxfer.quality.evaluate_grasps(
            cloud, _normals_of(cloud), [grasp, rng.choice([np.eye(4), None, "g", (np.eye(4), 0.05)])]
        )
    elif name == "read_fifo":
        p = work / "x.pcd"
        os.mkfifo(p)
        io.read_cloud(p)
    elif name == "read_missing":
        io.read_cloud(work / "missing.pcd")
    elif name == "read_dir":
        (work / "d.ply").mkdir()
        io.read_cloud(work / "d.ply")
    elif name == "read_nonutf8_name":
        p = os.fsdecode(bytes(work) + b"/\xde\xad.pcd")
        Path(p).write_bytes(b"junk")
        io.read_cloud(p)
    elif name == "config_nonutf8_name":
        p = os.fsdecode(bytes(work) + b"/\xde\xad.yaml")
        Path(p).write_bytes(b"num_threads: \xde\n")
        graspxfer.PlannerConfig.load(p)
    elif name.startswith("urdf_"):
        if name == "urdf_cycle":
            xml = (
                '<robot name="r"><link name="base"/><link name="a"/>'
                '<joint name="j" type="fixed"><parent link="a"/><child link="a"/></joint></robot>'
            )
            graspxfer.Robot.from_urdf_string(xml, "base", "a")
        elif name == "urdf_two_parents":
            xml = (
                '<robot name="r"><link name="base"/><link name="a"/><link name="b"/>'
                '<joint name="j0" type="fixed"><parent link="base"/><child link="a"/></joint>'
                '<joint name="j1" type="fixed"><parent link="base"/><child link="b"/></joint>'
                '<joint name="j2" type="fixed"><parent link="a"/><child link="b"/></joint></robot>'
            )
            graspxfer.Robot.from_urdf_string(xml, "base", "b")
        else:
            depth = rng.choice([1000, 30000])
            xml = '<robot name="r"><link name="base"/>' + "<a>" * depth + "</a>" * depth + "</robot>"
            graspxfer.Robot.from_urdf_string(xml, "base", "base")
    elif name == "db_symlink_out":
        db = work / "db"
        t = graspxfer.Template("c", "n", cloud)
        graspxfer.TemplateDatabase([t]).save(db)
        outside = work / "outside.pcd"
        io.write_cloud(outside, cloud)
        m = json.loads((db / MANIFEST).read_text())
        (db / "link.pcd").symlink_to(outside)
        m["templates"][0]["cloud"] = "link.pcd"
        (db / MANIFEST).write_text(json.dumps(m))
        graspxfer.TemplateDatabase.load(db)
    elif name in ("db_save_user_files", "db_killed_save", "db_roundtrip"):
        db = work / "db"
        t = graspxfer.Template("c", "n", cloud, None, [grasp])
        graspxfer.TemplateDatabase([t]).save(db)
        if name == "db_save_user_files":
            io.write_cloud(db / "mug_scan.pcd", cloud)
            m = json.loads((db / MANIFEST).read_text())
            m["templates"].append({"name": "scan", "category": "c", "cloud": "mug_scan.pcd", "grasps": []})
            m["templates"].append({"name": "self", "category": "c", "cloud": MANIFEST, "grasps": []})
            (db / MANIFEST).write_text(json.dumps(m))
            graspxfer.TemplateDatabase([t]).save(db)
            if not (db / "mug_scan.pcd").exists() or not (db / MANIFEST).exists():
                raise LostFile("save deleted a user file or the manifest")
        elif name == "db_killed_save":
            (db / ".n-0badc0de.pcd.tmp123.pcd").write_bytes(b"x")
            (db / ".templates.json.tmp").write_bytes(b"{")
            graspxfer.TemplateDatabase([t]).save(db)
            left = [p.name for p in db.iterdir() if ".tmp" in p.name]
            if left:
                raise AssertionError(f"temporaries left: {left}")
        else:
            a = graspxfer.TemplateDatabase.load(db)
            a.save(db)
            names1 = sorted(p.name for p in db.iterdir())
            b = graspxfer.TemplateDatabase.load(db)
            b.save(db)
            names2 = sorted(p.name for p in db.iterdir())
            c = graspxfer.TemplateDatabase.load(db)
            if names1 != names2:
                raise AssertionError(f"round trip renamed clouds: {names1} -> {names2}")
            if not np.array_equal(b.templates[0].grasps[0].pose, c.templates[0].grasps[0].pose):
                raise AssertionError("round trip changed pose bits")
    else:
        raise KeyError(name)


class LostFile(Exception):
    """A save removed a file it did not write."""
