"""The planner end to end from Python, the demo experiment and the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import Planner, PlannerConfig, Robot, demo, io, sim
from graspxfer.cli import main as cli_main
from shapes import cup_scene_plan_argv


@pytest.fixture(scope="module")
def small_demo():
    d = sim.make_demo(seed=0, n_per_category=2)
    return d, Planner(
        demo.demo_database(d.templates), Robot.fanuc_lr_mate_200id_7l(), demo.demo_config(d.T_camera_table)
    )


def test_plan_cup_gives_an_executable_grasp(small_demo):
    d, planner = small_demo
    cup = next(o for o in d.test_objects if o.category == "cup")
    plan = planner.plan(cup.cloud, cup.normals)
    assert plan.ok(), plan.message
    assert plan.category == "cup"
    assert plan.template_index == plan.recognition.template_index  # the recognised template's grasps
    assert len(plan.recognition.scores) == 6
    robot = Robot.fanuc_lr_mate_200id_7l()
    np.testing.assert_allclose(robot.fk(plan.joints), plan.T_base_flange, atol=1e-6)
    np.testing.assert_allclose(plan.T_base_grasp, planner.config.T_base_camera @ plan.T_camera_grasp, atol=1e-9)
    # The chosen grasp lies on the object: its centre within 2 cm of some object point.
    assert np.linalg.norm(cup.cloud - plan.T_camera_grasp[:3, 3], axis=1).min() < 0.02
    stages = [s for s, _ in plan.timings]
    assert stages == ["recognition", "transfer", "completion", "quality", "refinement", "total"]
    report = json.loads(plan.to_json())
    assert report["status"] == "ok" and report["chosen"]["name"] == plan.grasp.name


def test_plan_scene_segments_and_chooses(small_demo):
    d, planner = small_demo
    scene = sim.scene_cloud(["cup", "toy_humanoid"], seed=3)
    plan = planner.plan_scene(scene.cloud, scene.background)
    assert len(plan.segmentation.objects) >= 2
    assert plan.ok(), plan.message
    chosen = plan.chosen()
    assert chosen.category in ("cup", "toy_humanoid")


def test_config_round_trip_and_errors(tmp_path):
    c = PlannerConfig()
    c.quality.friction = 0.4
    c.rank_by = "epsilon"
    c.quality.ignore_approach_tilt = False
    c.orientation_search.backoff_step = 0.002
    c.orientation_search.min_tip_reach = 0.001
    assert PlannerConfig().template_fallbacks == 2
    c.template_fallbacks = 0
    c.recognition.align.nonrigid_starts = 2
    c.recognition.align.strain_weight = 0.2
    c.recognition.shape_weight, c.recognition.shape_radius = 1.5, 0.03
    assert (c.recognition.intrinsic_weight, c.recognition.intrinsic_points) == (1.0, 200)
    c.recognition.intrinsic_weight, c.recognition.intrinsic_points = 0.5, 150
    for name in ("c.json", "c.yaml"):
        c.save(str(tmp_path / name))
        d = PlannerConfig.load(str(tmp_path / name))
        assert d.quality.friction == pytest.approx(0.4) and d.rank_by == "epsilon"
        assert d.quality.ignore_approach_tilt is False
        assert (d.orientation_search.backoff_step, d.orientation_search.min_tip_reach) == (0.002, 0.001)
        assert d.template_fallbacks == 0
        assert (d.recognition.align.nonrigid_starts, d.recognition.align.strain_weight) == (2, 0.2)
        assert (d.recognition.shape_weight, d.recognition.shape_radius) == (1.5, 0.03)
        assert (d.recognition.intrinsic_weight, d.recognition.intrinsic_points) == (0.5, 150)
        assert d.recognition.criterion == graspxfer.recognition.Criterion.deformation
    (tmp_path / "bad.yaml").write_text("quality:\n  frictoin: 0.3\n")
    with pytest.raises(graspxfer.ConfigError, match="unknown field 'frictoin'"):
        PlannerConfig.load(str(tmp_path / "bad.yaml"))
    with pytest.raises(ValueError, match="rank_by"):
        c.rank_by = "best"


def test_demo_reduced_writes_a_sane_report(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a relative report folder, as the CLI's default
    res = demo.run_demo(n_per_category=1, seed=1, report_dir=Path("report"))
    assert res.confusion.sum() == 6
    assert 0.5 <= res.accuracy <= 1.0
    assert 0.0 <= res.executable_rate <= 1.0
    index = res.report.read_text()
    assert "Table II" in index and "confusion.png" in index
    assert (tmp_path / "report" / "confusion.png").stat().st_size > 1000
    headers, rows = demo.category_table(res)
    assert len(rows) == 6 and all(r[1] == 1 for r in rows)


def test_cli_plan_on_a_pcd_scene(tmp_path, small_demo, capsys):
    d, _ = small_demo
    _, argv = cup_scene_plan_argv(tmp_path, d.templates, demo.demo_config(d.T_camera_table))
    rc = cli_main(argv + ["--picture", str(tmp_path / "plan.png")])
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert rc == 0, plan["message"]
    assert plan["status"] == "ok"
    assert plan["objects"][plan["chosen_object"]]["category"] == "cup"
    assert len(plan["objects"][plan["chosen_object"]]["chosen"]["joints_rad"]) == 6
    assert (tmp_path / "plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_teach_then_errors(tmp_path, small_demo, capsys):
    d, _ = small_demo
    t = d.templates[0]
    io.write_cloud(str(tmp_path / "cup.ply"), t.cloud)
    grasps = [
        {"name": g.name, "pose": np.asarray(g.pose).tolist(), "width": g.width, "tags": list(g.tags)} for g in t.grasps
    ]
    (tmp_path / "grasps.json").write_text(json.dumps(grasps))
    db = tmp_path / "db"
    args = [
        "teach",
        "--cloud",
        str(tmp_path / "cup.ply"),
        "--grasps",
        str(tmp_path / "grasps.json"),
        "--category",
        "cup",
        "--name",
        "cup_a",
        "--templates",
        str(db),
    ]
    assert cli_main(args) == 0
    loaded = graspxfer.TemplateDatabase.load(str(db))
    assert len(loaded) == 1 and len(loaded[0].grasps) == len(grasps)
    assert cli_main(args) == 2  # already there without --replace
    assert "already has a template" in capsys.readouterr().err
    assert cli_main(["plan", "--scene", str(tmp_path / "missing.pcd"), "--templates", str(db)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.pcd" in err


def test_cli_version_and_help():
    out = subprocess.run([sys.executable, "-m", "graspxfer", "--version"], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == f"graspxfer {graspxfer.__version__}"
    for cmd in ("demo", "teach", "plan", "eval"):
        h = subprocess.run([sys.executable, "-m", "graspxfer", cmd, "--help"], capture_output=True, text=True)
        assert h.returncode == 0 and "usage: graspxfer " + cmd in h.stdout


def _plan_without_timings(plan) -> str:
    d = json.loads(plan.to_json())
    d.pop("timings_s", None)
    for s in d.get("recognition", {}).get("scores", []):
        s.pop("seconds", None)
    return json.dumps(d, sort_keys=True)


def _box_surface(centre_xy, size=0.08, step=0.005) -> np.ndarray:
    """The five visible faces of a size-m box standing on the table (table frame), on a step grid."""
    g = np.arange(0.0, size + 1e-9, step)
    a, b = (m.ravel() for m in np.meshgrid(g, g))
    z, s = np.zeros_like(a), np.full_like(a, size)
    faces = [np.c_[a, b, s], np.c_[a, z, b], np.c_[a, s, b], np.c_[z, a, b], np.c_[s, a, b]]
    p = np.unique(np.round(np.vstack(faces), 9), axis=0)
    p[:, :2] += np.asarray(centre_xy) - size / 2
    return p


@pytest.mark.parametrize("seed", [0, 3])
def test_a_box_elsewhere_on_the_table_leaves_the_objects_plan_bit_identical(small_demo, seed):
    # Issue 26 (stability): the scene's voxel lattice, plane and outlier statistics follow the whole
    # cloud; with local_cut each object is planned from its own cut, so an 8 cm box of points 25-35 cm
    # away changes nothing in the cup's plan (timings aside).
    _, planner = small_demo
    sc = sim.scene_cloud(["cup"], seed=seed, table_size=(1.0, 0.9))
    T_ct = sc.T_camera_table
    cup_c = sc.cloud[sc.labels == 0].mean(axis=0)
    cup_t = (np.linalg.inv(T_ct) @ np.append(cup_c, 1.0))[:3]

    def cup_plan(cloud):
        r = planner.plan_scene(cloud)
        near = [np.linalg.norm(r.segmentation.objects[k].centroid - cup_c) for k in r.object_indices]
        p = r.objects[int(np.argmin(near))]
        assert p.category == "cup" and p.ok(), p.message
        return _plan_without_timings(p)

    alone = cup_plan(sc.cloud)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        angle, dist = rng.uniform(0, 2 * np.pi), rng.uniform(0.25, 0.35)
        box = _box_surface(cup_t[:2] + dist * np.array([np.cos(angle), np.sin(angle)]))
        cloud = np.vstack([sc.cloud, box @ T_ct[:3, :3].T + T_ct[:3, 3]])
        assert cup_plan(cloud) == alone
