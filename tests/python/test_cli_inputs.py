"""graspxfer plan / teach / eval on sensor input, meshes and category maps (issue 15)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import cli, demo, io, report, sim
from shapes import CUBE_TRIANGLES

T_CT = sim.default_T_camera_table()
T_BC = demo.T_BASE_TABLE @ np.linalg.inv(T_CT)
POSE = " ".join(f"{v:.12g}" for v in T_BC.reshape(-1))


@pytest.fixture(scope="module")
def db_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("db") / "templates"
    demo.demo_database([sim.make_template(c) for c in ("cup", "wrench")]).save(str(d))
    return d


def depth_image(cloud, K, shape):
    """A z-buffer depth image (metres, 0 = no return) of a camera-frame cloud."""
    h, w = shape
    p = cloud[cloud[:, 2] > 0]
    u = np.round(K[0, 0] * p[:, 0] / p[:, 2] + K[0, 2]).astype(int)
    v = np.round(K[1, 1] * p[:, 1] / p[:, 2] + K[1, 2]).astype(int)
    ok = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    d = np.full(shape, np.inf)
    np.minimum.at(d, (v[ok], u[ok]), p[ok, 2])
    d[~np.isfinite(d)] = 0.0
    return d


def box_mesh(size=(0.08, 0.05, 0.03), inward=False):
    x, y, z = (s / 2 for s in size)
    v = np.array([[-x, -y, -z], [x, -y, -z], [x, y, -z], [-x, y, -z], [-x, -y, z], [x, -y, z], [x, y, z], [-x, y, z]])
    f = np.array(CUBE_TRIANGLES, np.int32)
    return io.Mesh(v, f[:, ::-1] if inward else f)


def test_plan_from_a_depth_png_and_intrinsics(tmp_path, db_dir, capsys):
    scene = sim.scene_cloud(["cup"], seed=0)
    K = np.array([[420.0, 0, 159.5], [0, 420.0, 119.5], [0, 0, 1]])
    d = depth_image(scene.cloud, K, (240, 320))
    io.write_depth_png(tmp_path / "depth.png", d)
    (tmp_path / "k.json").write_text(json.dumps({"fx": 420.0, "fy": 420.0, "cx": 159.5, "cy": 119.5}))
    rc = cli.main(
        [
            "plan",
            "--depth",
            str(tmp_path / "depth.png"),
            "--intrinsics",
            str(tmp_path / "k.json"),
            "--templates",
            str(db_dir),
            "--T-base-camera",
            POSE,
            "--out",
            str(tmp_path / "plan.json"),
            "--picture",
            str(tmp_path / "plan.png"),
        ]
    )
    err = capsys.readouterr().err
    assert "320 x 240 depth image" in err
    assert f"{int((d > 0).sum())} pixels with depth" in err
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["schema"] == "graspxfer.scene_plan/2" and len(plan["objects"]) >= 1
    assert "cup" in [o["category"] for o in plan["objects"]]
    assert rc == (0 if plan["status"] == "ok" else 1)
    assert (tmp_path / "plan.png").stat().st_size > 10000


def test_plan_input_errors_are_one_line(tmp_path, db_dir, capsys):
    assert cli.main(["plan", "--templates", str(db_dir), "--T-base-camera", POSE]) == 2
    assert "one of --scene" in capsys.readouterr().err
    (tmp_path / "d.png").write_bytes(b"\x89PNG\r\n\x1a\nbroken")
    assert (
        cli.main(
            [
                "plan",
                "--depth",
                str(tmp_path / "d.png"),
                "--intrinsics",
                str(tmp_path / "none.json"),
                "--templates",
                str(db_dir),
                "--T-base-camera",
                POSE,
            ]
        )
        == 2
    )
    assert "none.json" in capsys.readouterr().err
    assert (
        cli.main(["plan", "--scene", "x.pcd", "--rgb", "c.png", "--templates", str(db_dir), "--T-base-camera", POSE])
        == 2
    )
    assert "--rgb goes with --depth" in capsys.readouterr().err


def test_trial_camera_pose_from_the_table_plane():
    scene = sim.scene_cloud(["cup"], seed=0)
    T_bc, plane = cli.table_camera_pose(scene.cloud)
    table = scene.cloud[scene.labels == -1]
    up = (T_bc[:3, :3] @ table.T).T + T_bc[:3, 3]
    # the table lies at z = 0 of that base frame, the objects above it, the camera above both
    assert abs(np.median(up[:, 2])) < 0.004
    obj = scene.cloud[scene.labels >= 0]
    assert np.median((T_bc[:3, :3] @ obj.T).T[:, 2] + T_bc[2, 3]) > 0.01
    assert T_bc[2, 3] > 0.2
    n_true = T_CT[:3, 2]
    assert abs(abs(plane[:3] @ n_true) - 1.0) < 1e-3


def test_mesh_sampling_has_outward_normals_whatever_the_winding():
    for inward in (False, True):
        m = box_mesh(inward=inward)
        p, n = io.mesh_cloud(m, 500, seed=1)
        assert (np.einsum("ij,ij->i", n, p) > 0).all()
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)


def test_stable_pose_rests_a_box_on_its_largest_face():
    m = box_mesh((0.08, 0.05, 0.03))
    T = io.stable_pose(io.Mesh(np.asarray(m.vertices) @ np.array([[0, 0, 1.0], [1, 0, 0], [0, 1, 0]]).T, m.triangles))
    v = np.asarray(m.vertices) @ np.array([[0, 0, 1.0], [1, 0, 0], [0, 1, 0]]).T
    placed = v @ T[:3, :3].T + T[:3, 3]
    assert placed[:, 2].min() == pytest.approx(0.0, abs=1e-9)
    assert placed[:, 2].max() == pytest.approx(0.03, abs=1e-6)  # lying flat: the thinnest side is up
    assert abs(placed[:, 0].max() + placed[:, 0].min()) < 1e-9


def test_teach_uses_stored_normals_and_mesh_normals(tmp_path):
    grasps = tmp_path / "g.json"
    grasps.write_text(json.dumps([{"name": "side", "pose": np.eye(4).tolist(), "width": 0.05}]))
    m = box_mesh(inward=True)
    io.write_mesh(tmp_path / "box.ply", m)
    db = tmp_path / "db"
    assert (
        cli.main(
            [
                "teach",
                "--mesh",
                str(tmp_path / "box.ply"),
                "--grasps",
                str(grasps),
                "--category",
                "box",
                "--name",
                "box_mesh",
                "--templates",
                str(db),
            ]
        )
        == 0
    )
    t = graspxfer.TemplateDatabase.load(str(db))[0]
    p, n = np.asarray(t.cloud), np.asarray(t.normals)
    assert (np.einsum("ij,ij->i", n, p - p.mean(0)) > 0).mean() > 0.99  # outward, not towards a camera
    # a cloud file with normals: those normals, not re-estimated ones
    pts, nrm = io.mesh_cloud(m, 400, seed=2)
    io.write_cloud(tmp_path / "box.pcd", pts, nrm)
    assert (
        cli.main(
            [
                "teach",
                "--cloud",
                str(tmp_path / "box.pcd"),
                "--grasps",
                str(grasps),
                "--category",
                "box",
                "--name",
                "box_cloud",
                "--templates",
                str(db),
            ]
        )
        == 0
    )
    t = graspxfer.TemplateDatabase.load(str(db))[1]
    np.testing.assert_allclose(np.asarray(t.normals), nrm, atol=1e-6)  # float32 in the PCD


def test_plan_object_from_a_mesh(tmp_path, db_dir, capsys):
    obj = sim.make_object("cup", 2)
    placed = obj.mesh.transformed(T_CT @ obj.T_table_object)
    io.write_mesh(tmp_path / "mug.ply", placed)
    rc = cli.main(
        [
            "plan",
            "--object",
            "--mesh",
            str(tmp_path / "mug.ply"),
            "--mesh-points",
            "1500",
            "--templates",
            str(db_dir),
            "--T-base-camera",
            POSE,
            "--out",
            str(tmp_path / "p.json"),
        ]
    )
    plan = json.loads((tmp_path / "p.json").read_text())
    assert plan["category"] == "cup" and plan["object_points"] == 1500
    assert rc == (0 if plan["status"] == "ok" else 1)


def test_eval_with_a_category_map_writes_json_and_confusion(tmp_path, db_dir, capsys):
    root = tmp_path / "objects"
    for folder, cat, seed in (("cups", "cup", 4), ("wrenches", "wrench", 5), ("clamps", "pliers", 6)):
        (root / folder).mkdir(parents=True)
        o = sim.make_object(cat, seed)
        io.write_mesh(root / folder / f"{cat}_{seed}.ply", o.mesh)
    (tmp_path / "map.json").write_text(json.dumps({"cups": "cup", "wrenches": "wrench"}))
    out = tmp_path / "report"
    rc = cli.main(
        [
            "eval",
            "--objects",
            str(root),
            "--templates",
            str(db_dir),
            "--categories",
            str(tmp_path / "map.json"),
            "--yaws",
            "2",
            "--points",
            "800",
            "--out",
            str(out),
        ]
    )
    cap = capsys.readouterr()
    assert rc == 0
    assert "folder 'clamps' -> category 'clamps' matches no template category" in cap.err
    assert "folder 'cups'" not in cap.err
    assert "6/6" in cap.err  # progress
    assert "Confusion matrix" in cap.out and "failures" in cap.out
    j = json.loads((out / "eval.json").read_text())
    assert j["category_of_folder"] == {"clamps": "clamps", "cups": "cup", "wrenches": "wrench"}
    counts = np.array(j["confusion"]["counts"])
    assert counts.sum() == 6 and counts.shape == (3, 3)
    assert j["confusion"]["rows"] == ["cup", "wrench", "clamps"]
    assert j["confusion"]["columns"] == ["cup", "wrench", "unknown"]
    trials = [t for o in j["objects"] for t in o["trials"]]
    assert len(trials) == 6 and all(t["executable"] or t["reason"] for t in trials)
    assert sum(t["correct"] for t in trials) == counts[0, 0] + counts[1, 1]
    for row, truth in zip(counts, j["confusion"]["rows"]):
        assert row.sum() == sum(1 for t in trials for o in j["objects"] if t in o["trials"] and o["category"] == truth)
    assert all(Path(o["picture"]).exists() for o in j["objects"])
    assert (out / "confusion.png").exists()
    # --category forces every truth
    rc = cli.main(
        [
            "eval",
            "--objects",
            str(root / "cups"),
            "--templates",
            str(db_dir),
            "--category",
            "cup",
            "--yaws",
            "1",
            "--points",
            "800",
            "--out",
            str(tmp_path / "r2"),
            "--no-pictures",
        ]
    )
    assert rc == 0
    assert json.loads((tmp_path / "r2" / "eval.json").read_text())["category_of_folder"] == {"cups": "cup"}


def test_eval_places_objects_resting_on_the_table(tmp_path, db_dir):
    root = tmp_path / "objects" / "cups"
    root.mkdir(parents=True)
    o = sim.make_object("cup", 7)
    io.write_mesh(root / "mug.ply", o.mesh)
    cli.main(
        [
            "eval",
            "--objects",
            str(root.parent),
            "--templates",
            str(db_dir),
            "--categories",
            str(_write(tmp_path / "m.json", {"cups": "cup"})),
            "--yaws",
            "1",
            "--out",
            str(tmp_path / "r"),
            "--no-pictures",
        ]
    )
    j = json.loads((tmp_path / "r" / "eval.json").read_text())
    T_co = np.array(j["objects"][0]["trials"][0]["T_camera_object"])
    T_bo = np.asarray(j["T_base_camera"]) @ T_co
    v = o.mesh.vertices @ T_bo[:3, :3].T + T_bo[:3, 3]
    assert v[:, 2].min() == pytest.approx(0.0, abs=1e-6)  # on the table (z = 0 of the base)
    assert np.allclose(np.median(v[:, :2], axis=0), [0.45, 0.0], atol=0.06)
    # upright: the mug's opening faces up, as it stands (the demo mug's axis is its z)
    assert (T_bo[:3, :3] @ [0, 0, 1.0])[2] > 0.99


def _write(p, data):
    p.write_text(json.dumps(data))
    return p


# ------------------------------------------------------------------------------------ pictures


@pytest.fixture(scope="module")
def failing_planner(db_dir):
    cfg = demo.demo_config(T_CT)
    # Recognition works, every grasp then fails: the objects are 5 m out of the robot's reach.
    T = np.array(cfg.T_base_camera)
    T[0, 3] += 5.0
    cfg.T_base_camera = T
    return graspxfer.Planner(
        graspxfer.TemplateDatabase.load(str(db_dir)), graspxfer.Robot.fanuc_lr_mate_200id_7l(), cfg
    )


def test_picture_of_a_failed_scene_plan_shows_every_cluster_and_no_grasp(failing_planner, tmp_path):
    scene = sim.scene_cloud(["cup", "wrench"], seed=5)
    plan = failing_planner.plan_scene(scene.cloud)
    assert not plan.ok() and len(plan.segmentation.objects) >= 2
    pic = report.plan_picture(plan, scene_cloud=scene.cloud, T_plot_camera=T_BC)
    assert pic.chosen is None
    assert len(pic.clusters) == len(plan.segmentation.objects)
    for k, (lab, obj) in enumerate(zip(pic.labels, plan.objects)):
        assert not obj.ok()
        assert lab.startswith(f"{k}: {obj.category}\n{obj.status}: ")
    assert {"cup", "wrench"} <= {o.category for o in plan.objects}
    # drawn in the base frame (z up): the clusters stand above the table
    table_z = np.median((scene.background @ T_BC[:3, :3].T + T_BC[:3, 3])[:, 2])
    assert all(np.median(c[:, 2]) > table_z for c in pic.clusters)
    assert report.plot_plan(tmp_path / "failed.png", plan, scene.cloud, T_plot_camera=T_BC).stat().st_size > 10000


def test_picture_of_a_failed_object_plan_draws_no_phantom_grasp(failing_planner):
    obj = sim.make_object("cup", 3)
    cloud, normals = sim.sense_mesh(obj.mesh, obj.T_table_object, view="full", T_camera_table=T_CT)
    plan = failing_planner.plan(cloud, normals)
    assert not plan.ok()
    pic = report.plan_picture(plan, object_cloud=cloud)
    assert pic.chosen is None and len(pic.clusters) == 1
    assert pic.labels[0].startswith(f"cup\n{plan.status}: ") and pic.title.startswith(plan.status)
    assert plan.status != "ok"


def test_picture_of_a_plan_that_chose_draws_that_grasp(db_dir):
    planner = graspxfer.Planner(
        graspxfer.TemplateDatabase.load(str(db_dir)), graspxfer.Robot.fanuc_lr_mate_200id_7l(), demo.demo_config(T_CT)
    )
    obj = sim.make_object("cup", 3)
    cloud, normals = sim.sense_mesh(obj.mesh, obj.T_table_object, view="full", T_camera_table=T_CT)
    plan = planner.plan(cloud, normals)
    pic = report.plan_picture(plan, object_cloud=cloud, T_plot_camera=T_BC)
    if plan.ok():
        np.testing.assert_allclose(pic.chosen[0], T_BC @ np.asarray(plan.T_camera_grasp))
        assert pic.chosen[1] == pytest.approx(plan.grasp.width)
    else:
        assert pic.chosen is None


REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real"


def _plan_builtin(*inputs: str) -> tuple[int, dict]:
    """`graspxfer plan` of `inputs` with the built-in templates and the camera pose from the table,
    writing plan.json in the working folder: (exit code, that plan)."""
    rc = cli.main(["plan", *inputs, "--templates", "builtin", "--T-base-camera", "table", "--out", "plan.json"])
    return rc, json.loads(Path("plan.json").read_text())


@pytest.mark.skipif(
    not (REAL / "scenes" / "graspnet6dof_blue_mug.npy").exists(), reason="../shared/data/real is absent (a fresh clone)"
)
def test_the_readme_graspnet_command_plans(tmp_path, monkeypatch, capsys):
    """The one documented command from the GraspNet depth frame to a plan, exactly as README.md gives it."""
    import re
    import shlex

    root = Path(__file__).resolve().parents[2]
    text = (root / "README.md").read_text().replace("\\\n", " ")
    m = re.search(r"^graspxfer (plan --depth \S*graspnet6dof_blue_mug\.npy[^\n]*)$", text, re.MULTILINE)
    assert m, "README.md lost its GraspNet command"
    argv = shlex.split(m.group(1))
    argv = [str(root / a) if a.startswith("../shared") else a for a in argv]  # the README runs from the root
    monkeypatch.chdir(tmp_path)
    rc = cli.main(argv)
    err = capsys.readouterr().err
    assert "640 x 480 depth image" in err
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert rc == (0 if plan["status"] == "ok" else 1)
    assert len(plan["objects"]) >= 1 and (tmp_path / "plan.png").exists()


@pytest.mark.skipif(
    not (REAL / "scenes" / "graspnet6dof_blue_mug.npy").exists(), reason="../shared/data/real is absent (a fresh clone)"
)
def test_the_graspnet_mug_gets_an_executable_grasp_with_lccp(tmp_path, monkeypatch):
    """The real GraspNet frame (one camera, a blue mug): LCCP keeps the mug one cluster (DBSCAN cuts
    it into body, rim and handle, none of which is graspable alone), it is a cup, and its rim gets an
    executable grasp."""
    (tmp_path / "lccp.yaml").write_text("segmentation:\n  method: lccp\n")
    monkeypatch.chdir(tmp_path)
    rc, plan = _plan_builtin("--depth", str(REAL / "scenes" / "graspnet6dof_blue_mug.npy"), "--config", "lccp.yaml")
    assert rc == 0 and plan["status"] == "ok"
    assert len(plan["objects"]) == 1
    mug = plan["objects"][0]
    assert mug["category"] == "cup" and mug["status"] == "ok"
    chosen = mug["chosen"]
    assert chosen["name"].startswith("rim")
    assert mug["candidates"][chosen["index"]]["antipodal_score"] > 0.8


@pytest.mark.skipif(
    not (REAL / "scenes" / "pcl_table_scene_mug_stereo_textured.pcd").exists(),
    reason="../shared/data/real is absent (a fresh clone)",
)
def test_the_pcl_stereo_mug_gets_an_executable_grasp(tmp_path, monkeypatch):
    """PCL's real stereo scan of a mug on a table (one camera), with the library defaults: the mug is
    a cup and gets an executable grasp with a good antipodal score; the 22-voxel fluff beside it is
    too small to be anything."""
    monkeypatch.chdir(tmp_path)
    rc, plan = _plan_builtin("--scene", str(REAL / "scenes" / "pcl_table_scene_mug_stereo_textured.pcd"))
    assert rc == 0 and plan["status"] == "ok"
    cups = [o for o in plan["objects"] if o["category"] == "cup"]
    assert len(cups) == 1 and cups[0]["status"] == "ok"
    assert all(o["status"] == "too_few_points" for o in plan["objects"] if o is not cups[0])
    chosen = cups[0]["chosen"]
    assert cups[0]["candidates"][chosen["index"]]["antipodal_score"] > 0.8


# ------------------------------------------------------------------------------------ --roi


def test_plan_roi_crops_the_scene(tmp_path, db_dir, capsys):
    scene = sim.scene_cloud(["cup", "wrench"], seed=5)
    io.write_cloud(tmp_path / "scene.pcd", scene.cloud)
    base = ["plan", "--scene", str(tmp_path / "scene.pcd"), "--templates", str(db_dir), "--T-base-camera", POSE]
    labels = np.asarray(scene.labels)
    full = tmp_path / "full.json"
    cli.main(base + ["--out", str(full)])
    assert len(json.loads(full.read_text())["objects"]) == 2
    # A workspace box around the cup and the table near it (robot base frame): one cluster, the cup.
    B = scene.cloud @ T_BC[:3, :3].T + T_BC[:3, 3]
    lo, hi = np.array([0.30, 0.07, -0.05]), np.array([0.50, 0.25, 0.20])
    inside = np.all((B >= lo) & (B <= hi), axis=1)
    assert inside[labels == 0].all() and not inside[labels == 1].any()  # the scene is as this test expects
    out = tmp_path / "cup.json"
    cli.main(base + ["--roi", *map(str, lo), *map(str, hi), "--out", str(out)])
    objs = json.loads(out.read_text())["objects"]
    assert len(objs) == 1 and objs[0]["category"] == "cup"
    # The same points boxed in the camera frame.
    clo, chi = scene.cloud[inside].min(axis=0), scene.cloud[inside].max(axis=0)
    assert not np.all((scene.cloud[labels == 1] >= clo) & (scene.cloud[labels == 1] <= chi), axis=1).any()
    out = tmp_path / "cam.json"
    cli.main(base + ["--roi", *map(str, clo), *map(str, chi), "--roi-frame", "camera", "--out", str(out)])
    objs = json.loads(out.read_text())["objects"]
    assert len(objs) == 1 and objs[0]["category"] == "cup"
    # A box 2 m away holds nothing.
    out = tmp_path / "none.json"
    cli.main(base + ["--roi", "2", "2", "2", "2.5", "2.5", "2.5", "--out", str(out)])
    assert json.loads(out.read_text())["objects"] == []
    # A box with max below min is refused with a message naming the axis.
    capsys.readouterr()
    assert cli.main(base + ["--roi", "0", "0", "0", "1", "-1", "1"]) == 2
    err = capsys.readouterr().err
    assert "--roi" in err and "y is not" in err


def test_the_cli_reads_its_own_files_once_and_refuses_fifos_devices_and_junk(tmp_path, db_dir, capsys):
    import os
    import threading

    box = box_mesh()
    io.write_mesh(tmp_path / "box.ply", box)
    teach = [
        "teach",
        "--mesh",
        str(tmp_path / "box.ply"),
        "--category",
        "box",
        "--name",
        "b",
        "--templates",
        str(tmp_path / "db"),
    ]
    scene = str(tmp_path / "scene.pcd")
    io.write_cloud(scene, sim.scene_cloud(["cup"], seed=0).cloud)
    fifo = tmp_path / "pose.fifo"
    os.mkfifo(fifo)
    result = {}
    # A FIFO (a camera process's pipe) and /dev/zero: refused at once, not read forever.
    t = threading.Thread(
        target=lambda: result.setdefault(
            "rc", cli.main(["plan", "--scene", scene, "--templates", str(db_dir), "--T-base-camera", str(fifo)])
        )
    )
    t.start()
    t.join(20)
    assert not t.is_alive(), "reading --T-base-camera from a FIFO hung"
    assert result["rc"] == 2 and "not a regular file" in capsys.readouterr().err
    grasps_fifo = tmp_path / "grasps.fifo"
    os.mkfifo(grasps_fifo)
    assert cli.main(teach + ["--grasps", str(grasps_fifo)]) == 2
    assert "not a regular file" in capsys.readouterr().err
    if Path("/dev/zero").exists():
        assert cli.main(teach + ["--grasps", "/dev/zero"]) == 2
        assert "not a regular file" in capsys.readouterr().err
    # Files that hold the wrong thing: one line each, naming the file and what is wrong.
    cases = [
        ("pose.json", json.dumps({"rotation": [1, 0, 0]}), "--T-base-camera", "4x4 matrix"),
        ("nan.txt", " ".join(["nan"] * 16), "--T-base-camera", "not all finite"),
        ("bin.json", None, "--T-base-camera", "not UTF-8"),
    ]
    for name, text, flag, expect in cases:
        p = tmp_path / name
        if text is None:
            p.write_bytes(b"\xff\xfe\x00junk")
        else:
            p.write_text(text)
        assert cli.main(["plan", "--scene", scene, "--templates", str(db_dir), flag, str(p)]) == 2
        err = capsys.readouterr().err
        assert expect in err and name in err and len(err.strip().splitlines()) == 1, err
    for name, data, expect in [
        ("numbers.json", [1, 2, 3], "grasp 0: expected an object"),
        ("badpose.json", [{"pose": "eye", "width": 0.05}], "grasp 0"),
        ("badwidth.json", [{"pose": np.eye(4).tolist(), "width": {"mm": 50}}], "grasp 0"),
        ("badtags.json", [{"pose": np.eye(4).tolist(), "width": 0.05, "tags": "x"}], "tags"),
    ]:
        (tmp_path / name).write_text(json.dumps(data))
        assert cli.main(teach + ["--grasps", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert expect in err and name in err and len(err.strip().splitlines()) == 1, err
