"""Objects no template explains: the unknown decision (residual + uncovered fractions) and the
model-free grasps sampled on the object's own cloud."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import graspxfer as gx
from graspxfer import demo, sim

REAL = Path(__file__).resolve().parents[3] / "shared" / "data" / "real"
TABLE = np.array([0.0, 0.0, 1.0, 0.0])


def box_top(size=(0.10, 0.04, 0.05), n=2000, seed=2):
    """The top face of a box resting on the table z = 0, as a camera straight above sees it."""
    rng = np.random.default_rng(seed)
    p = np.column_stack([(rng.random(n) - 0.5) * size[0], (rng.random(n) - 0.5) * size[1], np.full(n, size[2])])
    return np.ascontiguousarray(p), np.ascontiguousarray(np.tile([0.0, 0.0, 1.0], (n, 1)))


@pytest.fixture(scope="module")
def database():
    return demo.demo_database([sim.make_template(c, seed=0) for c in sim.CATEGORIES])


def test_support_completion_and_sampled_grasps_on_a_box_seen_from_above():
    cloud, normals = box_top()
    model = gx.completion.support_completion(cloud, normals, TABLE)
    assert model.observed_count == len(cloud) and model.completed_count > 200
    walls = model.points[model.observed_count :]
    assert np.all((walls[:, 2] > 0) & (walls[:, 2] < 0.05))
    assert np.allclose(model.normals[model.observed_count :, 2], 0.0)
    ev = gx.quality.GraspEvaluator(model.points, model.normals)
    res = gx.completion.sample_grasps(model, ev, TABLE, np.array([0.0, 0.0, 0.6]))
    assert 0 < len(res.grasps) <= gx.completion.SamplingOptions().max_grasps
    assert list(res.scores) == sorted(res.scores, reverse=True)
    best = res.grasps[0]
    R = best.pose[:3, :3]
    assert abs(R[1, 1]) > 0.99 and R[2, 2] < -0.99  # across the 4 cm side, straight down
    assert best.width == pytest.approx(0.04, abs=0.006)
    assert np.linalg.norm(best.pose[:2, 3]) < 0.02
    assert res.qualities[0].antipodal_score > 0.9
    assert res.seconds < 1.0
    # The top face alone, without the table, holds no antipodal pair.
    top = gx.completion.support_completion(cloud, normals, None)
    assert top.completed_count == 0
    assert len(gx.completion.sample_grasps(top, gx.quality.GraspEvaluator(top.points, top.normals), None).grasps) == 0


def ball_seen_from(r, eye, n=6000):
    """A ball of radius r resting on the table at the origin, the part a camera at eye sees."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    a = i * np.pi * (3.0 - np.sqrt(5.0))
    u = np.column_stack([np.sqrt(1 - z * z) * np.cos(a), np.sqrt(1 - z * z) * np.sin(a), z])
    x = np.array([0.0, 0.0, r]) + r * u
    to_eye = eye - x
    seen = (x[:, 2] > 0.002) & (np.einsum("ij,ij->i", u, to_eye) / np.linalg.norm(to_eye, axis=1) > 0.12)
    return np.ascontiguousarray(x[seen]), np.ascontiguousarray(u[seen])


def test_support_completion_sweeps_a_limbs_wall_down_where_a_balls_far_side_is():
    r = 0.037
    eye = np.array([0.0, 0.0, r]) + 0.6 * np.array([-np.sqrt(0.5), 0.0, np.sqrt(0.5)])
    cloud, normals = ball_seen_from(r, eye)
    walls = gx.completion.support_completion(cloud, normals, TABLE)
    limbs = gx.completion.support_completion(cloud, normals, TABLE, viewpoint=eye)
    assert limbs.completed_count == walls.completed_count
    k = walls.observed_count
    assert np.sum(np.linalg.norm(walls.points[k:, :2], axis=1) < r - 0.008) > 20  # walls inside the ball
    assert np.all(np.abs(np.linalg.norm(limbs.points[k:, :2], axis=1) - r) < 0.006)  # on its outline

    def narrowest(model):  # the least (width - the ball's chord along the closing axis), m
        ev = gx.quality.GraspEvaluator(model.points, model.normals)
        res = gx.completion.sample_grasps(model, ev, TABLE, eye)
        assert len(res.grasps) > 0
        out = []
        for g in res.grasps:
            o, y = g.pose[:3, 3], g.pose[:3, 1]
            d = np.array([0.0, 0.0, r]) - o
            d2 = np.sum((d - d.dot(y) * y) ** 2)
            out.append(g.width - (2 * np.sqrt(r * r - d2) if d2 < r * r else 0.0))
        return min(out)

    assert narrowest(walls) < -0.01 and narrowest(limbs) > -0.006
    with pytest.raises(ValueError, match="viewpoint"):
        gx.completion.support_completion(cloud, normals, TABLE, viewpoint=np.array([np.nan, 0.0, 0.0]))


def test_sampling_rejects_bad_input_with_a_clear_error():
    cloud, normals = box_top(n=200)
    bad = cloud.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="cloud"):
        gx.completion.support_completion(bad, normals, TABLE)
    with pytest.raises(ValueError, match="normals"):
        gx.completion.support_completion(cloud, normals[:10], TABLE)
    with pytest.raises(ValueError, match="table_plane"):
        gx.completion.support_completion(cloud, normals, np.array([0.0, 0.0, 0.0, 1.0]))
    options = gx.completion.SamplingOptions()
    options.num_seeds = 0
    with pytest.raises(ValueError, match="num_seeds"):
        gx.completion.support_completion(cloud, normals, TABLE, options)
    with pytest.raises(ValueError, match="SamplingOptions.max_grasps"):
        gx.completion.SamplingOptions(max_grasps=-1)
    with pytest.raises(ValueError, match="completion_step"):
        gx.completion.SamplingOptions(completion_step=float("nan"))
    config = gx.PlannerConfig()
    with pytest.raises(ValueError, match="unknown_objects"):
        config.unknown_objects = "grab"
    config.sampling.max_axis_tilt = 3.0
    with pytest.raises(ValueError, match="sampling.max_axis_tilt"):
        config.validate()


def test_an_unknown_box_is_grasped_from_its_own_cloud_and_says_so(database):
    # A 5 x 5 x 7 cm box seen from straight above is no demo category.
    T_camera_table = np.linalg.inv(np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.6], [0, 0, 0, 1.0]]))
    cloud, normals = box_top(size=(0.05, 0.05, 0.07), n=1500, seed=4)
    cam = cloud @ T_camera_table[:3, :3].T + T_camera_table[:3, 3]
    cam_n = normals @ T_camera_table[:3, :3].T
    config = demo.demo_config(T_camera_table)
    planner = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), config)
    plan = planner.plan(np.ascontiguousarray(cam), np.ascontiguousarray(cam_n))
    assert not plan.recognition.known
    assert plan.ok(), plan.message
    assert plan.category == "unknown" and plan.source == "sampled" and plan.template_index == -1
    assert "unknown object" in plan.message and "sampled grasp" in plan.message
    assert plan.grasp.width == pytest.approx(0.05, abs=0.006)
    assert plan.sampled_model.completed_count > 0
    assert plan.seconds("sampling") > 0.0
    j = json.loads(plan.to_json())
    assert j["source"] == "sampled" and j["chosen"]["source"] == "sampled"
    assert j["sampled_model"]["completed_points"] == plan.sampled_model.completed_count
    assert all("unexplained" in s and "object_coverage" in s for s in j["recognition"]["scores"])
    # skip: the paper's behaviour, no grasp.
    config.unknown_objects = "skip"
    skipped = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), config).plan(
        np.ascontiguousarray(cam), np.ascontiguousarray(cam_n)
    )
    assert skipped.status == "unknown_category" and skipped.source == "none"


def test_the_unknown_decision_adds_the_uncovered_fractions(database):
    d = sim.make_demo(seed=0, n_per_category=1, view="partial")
    cup = next(o for o in d.test_objects if o.category == "cup")
    res = gx.recognition.Recognizer(database, demo.demo_config(d.T_camera_table).recognition).recognize(
        np.ascontiguousarray(cup.cloud)
    )
    assert res.known and res.category == "cup"
    o = gx.recognition.RecognitionOptions()
    for s in res.scores:
        assert 0.0 <= s.object_coverage <= 1.0 and 0.0 <= s.template_coverage <= 1.0
        extrinsic = s.normalized_score + o.coverage_weight * ((1 - s.object_coverage) + (1 - s.template_coverage))
        assert s.unexplained == pytest.approx(
            min(extrinsic, o.intrinsic_weight * max(0.0, s.intrinsic_score)), abs=1e-12
        )
    assert res.normalized_score == pytest.approx(min(s.unexplained for s in res.scores if s.rigidly_covered), abs=1e-12)
    # coverage_weight 0: the residuals alone decide, as before.
    off = demo.demo_config(d.T_camera_table).recognition
    off.coverage_weight = 0.0
    r0 = gx.recognition.Recognizer(database, off).recognize(np.ascontiguousarray(cup.cloud))
    assert r0.normalized_score == pytest.approx(
        min(min(s.normalized_score, max(0.0, s.intrinsic_score)) for s in r0.scores), abs=1e-12
    )


@pytest.mark.skipif(
    not (REAL / "untaught" / "ycb_024_bowl.obj").exists(), reason="../shared/data/real is absent (a fresh clone)"
)
@pytest.mark.parametrize("name", ["ycb_024_bowl.obj", "ycb_029_plate.obj"])
def test_a_real_bowl_and_plate_are_unknown_and_get_sampled_grasps(database, name):
    """The issue's case: a bowl was planned as a wrench. Seen from above and at 45 degrees."""
    mesh = gx.io.read_mesh(str(REAL / "untaught" / name))
    v = mesh.vertices
    T_rest = np.eye(4)
    T_rest[:3, 3] = [-(v[:, 0].min() + v[:, 0].max()) / 2, -(v[:, 1].min() + v[:, 1].max()) / 2, -v[:, 2].min()]
    for elevation in (90.0, 45.0):
        e = np.deg2rad(elevation)
        eye = np.array([0.6 * np.cos(e), 0.0, 0.6 * np.sin(e) + 0.02])
        z = (np.array([0.0, 0.0, 0.02]) - eye) / np.linalg.norm(eye - [0.0, 0.0, 0.02])
        x = np.cross(z, [0.0, 0.0, 1.0])
        x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([0.0, 1.0, 0.0])
        T_table_camera = np.eye(4)
        T_table_camera[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T_table_camera[:3, 3] = eye
        T_ct = np.linalg.inv(T_table_camera)
        cloud, normals = sim.sense_mesh(mesh, T_rest, view="partial", T_camera_table=T_ct, seed=3)
        plan = gx.Planner(database, gx.Robot.fanuc_lr_mate_200id_7l(), demo.demo_config(T_ct)).plan(
            np.ascontiguousarray(cloud), np.ascontiguousarray(normals)
        )
        assert plan.category == "unknown", (elevation, plan.message)
        assert not plan.recognition.known and plan.recognition.reason.startswith("no template explains it")
        assert plan.ok() and plan.source == "sampled", plan.message


def test_the_rigid_coverage_floor_is_the_templates_own_and_travels_with_it(tmp_path, database):
    """Template.min_rigid_coverage: the demo templates carry their calibrated floors, a database
    saves and loads them, pickling keeps them, and a bad value is an error naming the field."""
    import pickle

    floors = {t.category: t.min_rigid_coverage for t in database}
    assert floors == sim.dataset.RIGID_COVERAGE_FLOOR
    assert gx.recognition.RecognitionOptions().min_rigid_coverage == 0.7
    database.save(str(tmp_path / "db"))
    loaded = gx.TemplateDatabase.load(str(tmp_path / "db"))
    assert {t.category: t.min_rigid_coverage for t in loaded} == floors
    t = pickle.loads(pickle.dumps(loaded[0]))
    assert t.min_rigid_coverage == floors[t.category]
    # An uncalibrated template (negative) is saved without the field and the option applies.
    plain = gx.Template("box", "plain", *box_top())
    assert plain.min_rigid_coverage < 0
    db = gx.TemplateDatabase()
    db.add(plain)
    db.save(str(tmp_path / "plain"))
    assert "min_rigid_coverage" not in (tmp_path / "plain" / "templates.json").read_text()
    manifest = json.loads((tmp_path / "db" / "templates.json").read_text())
    manifest["templates"][0]["min_rigid_coverage"] = 1.5
    (tmp_path / "db" / "templates.json").write_text(json.dumps(manifest))
    with pytest.raises(gx.ConfigError, match="min_rigid_coverage"):
        gx.TemplateDatabase.load(str(tmp_path / "db"))
    plain.min_rigid_coverage = 2.0
    with pytest.raises(ValueError, match="min_rigid_coverage"):
        plain.check()


def test_calibration_from_examples_keeps_a_bending_category_known(database):
    """A cable adapter template calibrated anew from bent example parts gets their least coverage
    less the margin; with the rigid floor of a rigid category instead, bent parts are unknown."""
    d = sim.make_demo(seed=5, n_per_category=6, view="full")
    options = demo.demo_config(d.T_camera_table).recognition
    cables = [np.ascontiguousarray(o.cloud) for o in d.test_objects if o.category == "cable_adapter"]
    spec = next(t for t in d.templates if t.category == "cable_adapter")
    t = spec.template
    cov = gx.recognition.calibrate_rigid_coverage(t, cables[:3], options, margin=0.1)
    assert len(cov) == 3 and all(0.0 <= c <= 1.0 for c in cov)
    assert t.min_rigid_coverage == pytest.approx(max(0.0, min(cov) - 0.1), abs=1e-12)
    with pytest.raises(ValueError, match="examples"):
        gx.recognition.calibrate_rigid_coverage(t, [], options)
    with pytest.raises(ValueError, match=r"examples\[0\]"):
        gx.recognition.calibrate_rigid_coverage(t, [np.zeros((4, 2))], options)
    # The same template held to a rigid category's floor loses the bent parts.
    rigid = gx.Template(t.category, t.name, t.cloud, t.normals, t.grasps)
    rigid.min_rigid_coverage = 0.95
    db = gx.TemplateDatabase()
    db.add(rigid)
    strict = [gx.recognition.Recognizer(db, options).recognize(c) for c in cables]
    assert sum(not r.known for r in strict) >= 3
    assert all(r.scores[0].min_rigid_coverage == 0.95 for r in strict)


@pytest.mark.skipif(
    not (REAL / "untaught" / "ycb_035_power_drill.obj").exists(), reason="../shared/data/real is absent (a fresh clone)"
)
def test_untaught_tools_are_unknown_against_real_templates_and_the_category_meshes_known():
    """eval_open_set's database (one real template per category, uncalibrated: the option's 0.7
    floor): the power drill and the banana were clamps and pliers before the floor (the views of
    eval_open_set.py, seed 0); a box wrench and a YCB mug of the taught categories stay known."""
    import sys
    import zlib

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from eval_one_view import REAL as OBJECTS
    from eval_one_view import build_database, read_mesh
    from eval_open_set import UNTAUGHT, views

    db, _ = build_database(np.random.default_rng(0))
    cases = {
        UNTAUGHT / "ycb_035_power_drill.obj": "unknown",
        UNTAUGHT / "ycb_011_banana.obj": "unknown",
        OBJECTS / "wrenches" / "workshop_box_wrench_mesh_mm.ply": "wrenches",
        OBJECTS / "cups" / "ycb_025_mug.obj": "cups",
    }
    for path, want in cases.items():
        rng = np.random.default_rng([0, zlib.crc32(path.name.encode())])
        for name, cloud, _n, T_ct in views(read_mesh(path), 4, rng):
            res = gx.recognition.Recognizer(db, demo.demo_config(T_ct).recognition).recognize(
                np.ascontiguousarray(cloud)
            )
            assert res.category == want, (path.name, name, res.reason)
