"""One camera view of an object: completion by the template, visible-only recognition, local pose
refinement, fragments and units."""

from __future__ import annotations

import json

import numpy as np
import pytest

import graspxfer as gx
from graspxfer import demo, sim


@pytest.fixture(scope="module")
def cup_template():
    return sim.make_template("cup", seed=0)


@pytest.fixture(scope="module")
def database():
    return demo.demo_database([sim.make_template(c, seed=0) for c in sim.CATEGORIES])


def view_of(template, T_camera_table, rng, T_table_object=None):
    """One camera's cloud of the template's own mesh, at rest at the table origin."""
    obj = sim.make_object("cup", variant="template")
    T = obj.T_table_object if T_table_object is None else T_table_object
    return sim.sense_mesh(
        template.mesh, T, view="partial", T_camera_table=T_camera_table, seed=int(rng.integers(1 << 31))
    )


def camera_above(height: float = 0.6) -> np.ndarray:
    T = np.eye(4)  # T_table_camera: at (0, 0, h) looking straight down (camera z = -table z)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = [0.0, 0.0, height]
    return np.linalg.inv(T)


def test_cup_seen_from_straight_above_is_a_cup(database, cup_template):
    rng = np.random.default_rng(1)
    cloud, _ = view_of(cup_template, camera_above(), rng)
    assert gx.completion.is_single_view(cloud)
    res = gx.recognition.recognize(cloud, database)
    assert res.single_view
    assert res.category == "cup", (res.category, res.normalized_score, res.reason)
    # Scored on the whole template, the unseen walls and bottom count against the match.
    full = gx.recognition.recognize(cloud, database, gx.recognition.RecognitionOptions(visible_only=False))
    cup = [s for s in res.scores if s.category == "cup"][0]
    cup_full = [s for s in full.scores if s.category == "cup"][0]
    assert cup.score < cup_full.score


def test_full_views_are_scored_as_before(database):
    d = sim.make_demo(seed=0, n_per_category=1)
    obj = d.test_objects[0]
    a = gx.recognition.recognize(obj.cloud, database)
    b = gx.recognition.recognize(obj.cloud, database, gx.recognition.RecognitionOptions(visible_only=False))
    assert not a.single_view
    assert [s.score for s in a.scores] == [s.score for s in b.scores]


def test_a_30_point_fragment_of_a_mug_is_unknown(database):
    d = sim.make_demo(seed=0, n_per_category=1, view="partial")
    cup = next(o for o in d.test_objects if o.category == "cup")
    # The 30 points nearest one point of the mug: a patch of its wall or handle.
    seed = cup.cloud[np.argmax(cup.cloud[:, 0])]
    fragment = cup.cloud[np.argsort(np.linalg.norm(cup.cloud - seed, axis=1))[:30]]
    res = gx.recognition.recognize(np.ascontiguousarray(fragment), database)
    assert not res.known and res.category == "unknown"
    assert "size" in res.reason and "fragment" in res.reason
    assert min(s.size_ratio for s in res.scores) > 2.5
    # The planner does not plan it either: too few points (min_object_points = 40).
    planner = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), demo.demo_config(d.T_camera_table))
    plan = planner.plan(np.ascontiguousarray(fragment))
    assert plan.status == "too_few_points" and "min_object_points" in plan.message
    config = demo.demo_config(d.T_camera_table)
    config.min_object_points = 20
    config.unknown_objects = "skip"
    plan = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), config).plan(np.ascontiguousarray(fragment))
    assert plan.status == "unknown_category" and "size" in plan.message
    # By default an unknown object's grasps are sampled on its own cloud; the plan still says why it is unknown.
    config.unknown_objects = "sample"
    plan = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), config).plan(np.ascontiguousarray(fragment))
    assert plan.category == "unknown" and "size" in plan.message
    assert plan.source == "sampled"


def test_clouds_in_millimetres_or_kilometres_raise(database, cup_template):
    cloud = np.ascontiguousarray(cup_template.cloud + [0.0, 0.0, 0.6])
    with pytest.raises(ValueError, match="millimetres"):
        gx.recognition.recognize(cloud * 1000.0, database)
    with pytest.raises(ValueError, match="kilometres"):
        gx.recognition.recognize(cloud * 1e-3, database)
    planner = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), gx.PlannerConfig())
    with pytest.raises(ValueError, match="metres"):
        planner.plan(cloud * 1000.0)
    assert gx.recognition.cloud_diameter(cloud) == pytest.approx(
        np.max(np.linalg.norm(cloud[:, None] - cloud[None], axis=2)), rel=0.05
    )


def test_completion_predicts_the_unseen_side(database, cup_template):
    rng = np.random.default_rng(2)
    T_ct = sim.default_T_camera_table()
    cloud, normals = view_of(cup_template, T_ct, rng)
    res = gx.recognition.recognize(cloud, database)
    assert res.category == "cup"
    tmpl = database.templates[res.template_index]
    model = gx.completion.complete_object(cloud, tmpl, res.warp, normals)
    assert model.observed_count == len(cloud) and model.observed[: len(cloud)].all()
    assert not model.observed[len(cloud) :].any()
    assert model.predicted_count > 0.3 * len(cloud)
    # The predicted points lie on the real mug (its mesh in the camera frame) within a few mm.
    obj = sim.make_object("cup", variant="template")
    mesh = cup_template.mesh.transformed(T_ct @ obj.T_table_object)
    truth = sim.sensor._surface_samples(mesh, np.random.default_rng(0), spacing=0.002)[0]
    pred = model.points[~model.observed]
    d = np.array([np.min(np.linalg.norm(truth - p, axis=1)) for p in pred[::5]])
    assert np.median(d) < 0.004, np.median(d)
    # The unseen side is now there: much more of the real mug lies within 5 mm of the model.
    from scipy.spatial import cKDTree

    covered_obs = np.mean(cKDTree(cloud).query(truth)[0] < 0.005)
    covered_model = np.mean(cKDTree(model.points).query(truth)[0] < 0.005)
    assert covered_model > max(covered_obs + 0.1, 0.85), (covered_obs, covered_model)
    with pytest.raises(ValueError):
        gx.completion.complete_object(cloud, tmpl, None)


def test_planner_reports_completion_and_refinement(database, cup_template):
    rng = np.random.default_rng(3)
    T_ct = sim.default_T_camera_table()
    cloud, normals = view_of(cup_template, T_ct, rng)
    config = demo.demo_config(T_ct)
    config.pose_refinement.enabled = True
    planner = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), config)
    plan = planner.plan(cloud, normals)
    assert plan.category == "cup"
    assert any(c.pose_refinement.evaluations > 1 for c in plan.candidates)
    assert plan.completion.observed_count == len(cloud) and plan.completion.predicted_count > 0
    assert [s for s, _ in plan.timings][:4] == ["recognition", "transfer", "completion", "quality"]
    for c in plan.candidates:
        pr = c.pose_refinement
        assert pr.evaluations >= 1
        assert abs(pr.approach_shift) <= config.pose_refinement.max_approach_shift + 1e-12
        if not pr.moved:
            np.testing.assert_allclose(c.grasp.pose, c.transferred.grasp.pose)
    report = json.loads(plan.to_json())
    assert report["completion"]["predicted_points"] == plan.completion.predicted_count
    assert "T_camera_grasp_transferred" in report["candidates"][0]
    # Off reproduces the observed-cloud behaviour: no predicted points, transferred poses kept.
    config.completion.enabled = False
    config.pose_refinement.enabled = False
    off = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), config).plan(cloud, normals)
    assert off.completion.predicted_count == 0 and len(off.completion.points) == 0
    for c in off.candidates:
        np.testing.assert_allclose(c.grasp.pose, c.transferred.grasp.pose)
        assert not c.pose_refinement.moved


def test_options_round_trip_and_validate(tmp_path):
    c = gx.PlannerConfig()
    assert c.completion.enabled and c.recognition.visible_only and not c.pose_refinement.enabled
    c.completion.sensor_noise = 0.006
    c.pose_refinement.approach_steps = 9
    c.recognition.max_size_ratio = 3.0
    c.min_object_points = 60
    path = tmp_path / "c.yaml"
    c.save(str(path))
    d = gx.PlannerConfig.load(str(path))
    assert d.completion.sensor_noise == 0.006 and d.pose_refinement.approach_steps == 9
    assert d.recognition.max_size_ratio == 3.0 and d.min_object_points == 60
    c.pose_refinement.approach_steps = 8
    with pytest.raises(ValueError, match="approach_steps"):
        c.validate()
    c.pose_refinement.approach_steps = 7
    c.completion.sensor_noise = float("nan")
    with pytest.raises(ValueError, match="sensor_noise"):
        c.validate()
    with pytest.raises(ValueError, match="unknown option"):
        gx.completion.CompletionOptions(noise=1.0)
    assert gx.completion.PoseRefinementOptions(max_tilt=0.1).max_tilt == 0.1


def test_plan_cli_needs_a_camera_pose(tmp_path, database):
    from graspxfer.cli import main as cli_main

    db_dir = tmp_path / "db"
    database.save(str(db_dir))
    cloud = sim.make_demo(seed=0, n_per_category=1).test_objects[0].cloud
    gx.io.write_cloud(str(tmp_path / "o.pcd"), cloud)
    rc = cli_main(["plan", "--scene", str(tmp_path / "o.pcd"), "--templates", str(db_dir), "--object"])
    assert rc != 0
    cfg = tmp_path / "cell.json"
    c = gx.PlannerConfig()
    c.T_base_camera = demo.demo_config(sim.default_T_camera_table()).T_base_camera
    c.save(str(cfg))
    rc = cli_main(
        [
            "plan",
            "--scene",
            str(tmp_path / "o.pcd"),
            "--templates",
            str(db_dir),
            "--object",
            "--config",
            str(cfg),
            "--out",
            str(tmp_path / "plan.json"),
        ]
    )
    assert (tmp_path / "plan.json").exists()


def _flat_wrench_plans(level_near_table):
    """The demo's wrench_00 (seed 0) from one camera: a flat part on the table, whose one-view
    registration leaves the taught grasps' closing axes tilted 7-8 degrees out of the table plane."""
    demo_set = sim.make_demo(seed=0, n_per_category=1, view="partial")
    wrench = next(o for o in demo_set.test_objects if o.category == "wrench")
    config = demo.demo_config(demo_set.T_camera_table)
    config.level_near_table = level_near_table
    planner = gx.Planner(demo.demo_database(list(demo_set.templates)), gx.Robot.fanuc_lr_mate_200id_7l(), config)
    plan = planner.plan(np.ascontiguousarray(wrench.cloud), np.ascontiguousarray(wrench.normals))
    return demo_set, wrench, config, plan


def _closing_tilt(plan, table_plane) -> float:
    n = np.asarray(table_plane[:3]) / np.linalg.norm(table_plane[:3])
    return float(np.degrees(np.arcsin(abs(np.asarray(plan.T_camera_grasp)[:3, 1] @ n))))


def test_a_flat_part_is_grasped_with_its_closing_axis_level_and_its_pads_on_it():
    _, _, config, plan = _flat_wrench_plans(0.2618)
    assert plan.ok(), plan.message
    chosen = plan.candidates[plan.chosen]
    assert np.degrees(chosen.levelled) > 3.0
    assert _closing_tilt(plan, config.table_plane) < 1e-6
    assert chosen.quality.ok
    assert json.loads(plan.to_json())["candidates"][plan.chosen]["levelled_rad"] == pytest.approx(chosen.levelled)
    # Not levelled, the tilted gripper's lower finger reaches the table: it is drawn back the whole
    # 10 mm, and its pads hold the wrench by the top edges only.
    _, _, config0, before = _flat_wrench_plans(0.0)
    assert all(c.levelled == 0.0 for c in before.candidates)
    assert before.ok(), before.message
    assert _closing_tilt(before, config0.table_plane) > 3.0
    assert before.orientation_search.backoff == pytest.approx(config0.gripper.finger_tip)
    assert plan.orientation_search.backoff < before.orientation_search.backoff - 0.002


def test_the_levelled_flat_part_lifts_in_physics():
    pytest.importorskip("mujoco", reason="the physics check needs graspxfer[sim] (MuJoCo)")
    from graspxfer.sim import plans as sim_plans

    demo_set, wrench, config, plan = _flat_wrench_plans(0.2618)
    assert plan.ok(), plan.message
    result = sim_plans.simulate_plan(wrench.mesh, wrench.T_camera_object, demo_set.T_camera_table, plan, config.gripper)
    assert result.success, result.message
    assert result.lift_height > 0.15
    # The tilted grasp of the same wrench slips out of the pads' tips.
    _, _, _, before = _flat_wrench_plans(0.0)
    slipped = sim_plans.simulate_plan(
        wrench.mesh, wrench.T_camera_object, demo_set.T_camera_table, before, config.gripper
    )
    assert not slipped.success
    assert slipped.lift_height < 0.05


def test_pose_refinement_is_the_fallback_when_no_transferred_grasp_is_executable():
    """Taught grasps turned 35 degrees about their approach axis miss the friction cone (atan 0.5 =
    26.6 degrees) everywhere: without the fallback nothing passes the quality stage; with it (the
    default) the local pose search turns them back by its bound (15 degrees) and the plan is
    executable. A plan whose transferred grasps are executable is not touched by it."""
    tmpl = demo.demo_database([sim.make_template("cup", seed=0)]).templates[0]
    d = sim.make_demo(seed=0, n_per_category=1)
    cup = next(o for o in d.test_objects if o.category == "cup")
    robot = gx.Robot.fanuc_lr_mate_200id_7l()

    def plan(turn_deg: float, fallback: bool):
        a = np.deg2rad(turn_deg)
        R = np.eye(4)
        R[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        db = gx.TemplateDatabase()
        db.add(
            gx.Template(
                "cup",
                "cup",
                tmpl.cloud,
                tmpl.normals,
                [gx.Grasp(g.name, np.asarray(g.pose) @ R, g.width) for g in tmpl.grasps],
            )
        )
        config = demo.demo_config(d.T_camera_table)
        assert config.pose_refinement.fallback and not config.pose_refinement.enabled
        config.pose_refinement.fallback = fallback
        config.sample_on_failure = False  # the transferred grasps alone
        return gx.Planner(db, robot, config).plan(cup.cloud, cup.normals), config

    off, _ = plan(35.0, False)
    assert off.status == "no_valid_grasp" and not off.refined_as_fallback
    assert all(c.quality.status != gx.quality.QualityStatus.Ok for c in off.candidates)
    assert all(not c.pose_refinement.moved for c in off.candidates)
    on, config = plan(35.0, True)
    assert on.ok() and on.refined_as_fallback, on.message
    assert "no transferred pose was executable" in on.message
    chosen = on.candidates[on.chosen]
    assert (
        chosen.pose_refinement.moved
        and chosen.pose_refinement.transferred_quality.status != gx.quality.QualityStatus.Ok
    )
    assert abs(chosen.pose_refinement.rotation) == pytest.approx(config.pose_refinement.max_rotation)
    assert chosen.quality.antipodal_score > 0.2
    assert json.loads(on.to_json())["chosen"]["refined_as_fallback"] is True
    # Executable as taught: identical plans with and without the fallback.
    a, _ = plan(0.0, True)
    b, _ = plan(0.0, False)
    assert a.ok() and b.ok() and not a.refined_as_fallback
    np.testing.assert_array_equal(a.T_base_flange, b.T_base_flange)
    assert all(not c.pose_refinement.moved for c in a.candidates)
