"""Recognition from Python: turned and flipped objects, grasps on the ground truth, unknown, options."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import graspxfer
import shapes


def mug(n: int, seed: int) -> np.ndarray:
    return shapes.mug(n, seed, tube=0.006, handle_radius=0.025, wall=0.75, bottom=0.9)


def box(n: int, seed: int, size=(0.1, 0.06, 0.04)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-0.5, 0.5, (n, 3))
    face = rng.integers(0, 3, n)
    p[np.arange(n), face] = np.sign(p[np.arange(n), face]) * 0.5
    return p * np.asarray(size)


def rod(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * np.pi, n)
    return np.c_[0.005 * np.cos(a), 0.005 * np.sin(a), rng.uniform(-0.15, 0.15, n)]


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


FLIP = np.diag([1.0, -1.0, -1.0])
MUG_CENTRE = mug(1000, 1).mean(axis=0)
BOX_CENTRE = box(1000, 1).mean(axis=0)


@pytest.fixture(scope="module")
def db() -> graspxfer.TemplateDatabase:
    X = mug(1000, 1) - MUG_CENTRE
    grasps = []
    for k, i in enumerate([5, 250, 600]):
        y = -X[i] / np.linalg.norm(X[i])
        z = np.cross(y, [0, 0, 1.0])
        z /= np.linalg.norm(z)
        T = np.eye(4)
        T[:3, :3] = np.c_[np.cross(y, z), y, z]
        T[:3, 3] = 0.7 * X[i]
        grasps.append(graspxfer.Grasp(f"g{k}", T, 0.03))
    d = graspxfer.TemplateDatabase()
    d.add(graspxfer.Template("mug", "mug_1", X, None, grasps))
    d.add(graspxfer.Template("box", "box_1", box(1000, 1) - BOX_CENTRE))
    return d


@pytest.mark.parametrize("yaw,flip", [(0.3, False), (2.0, True), (3.9, False), (5.5, True)])
def test_turned_and_flipped_mug_is_recognised_and_grasps_land_on_the_truth(db, yaw, flip):
    R = rot_z(yaw) @ (FLIP if flip else np.eye(3))
    t = np.array([0.2, -0.1, 0.6])
    Y = (mug(1000, 50) - MUG_CENTRE) @ R.T + t
    res = graspxfer.recognition.recognize(Y, db)
    assert res.known and res.category == "mug" and res.template_index == res.template == 0
    assert [s.category for s in res.scores] == ["mug", "box"]
    assert res.scores[1].score > 1.3 * res.scores[0].score
    best = res.scores[0]
    assert res.score == best.score
    assert best.score == pytest.approx(best.dissimilarity + 0.1 * best.strain * res.object_rms_radius, rel=1e-12)
    assert 0.0 <= best.strain < 0.3  # a new scan of the template's own shape barely strains it
    assert res.scores[0].alignment.hypotheses == 48
    tmpl = db[res.template_index]
    moved = graspxfer.transfer.transfer_grasps(tmpl.grasps, res.warp)
    for g, m in zip(tmpl.grasps, moved):
        assert np.linalg.norm(m.grasp.position - (R @ g.position + t)) < 0.005
        assert m.source_name == g.name


def test_unknown_object(db):
    res = graspxfer.recognition.recognize(rod(600, 3), db)
    assert not res.known and res.category == "unknown"
    assert res.nearest_category in ("mug", "box") and res.warp is not None
    assert res.normalized_score > graspxfer.recognition.RecognitionOptions().unknown_threshold
    loose = graspxfer.recognition.RecognitionOptions(unknown_threshold=100.0)
    assert not graspxfer.recognition.recognize(rod(600, 3), db, loose).known  # the rigid fit covers too little of a rod
    loose.min_rigid_coverage = 0.0
    assert graspxfer.recognition.recognize(rod(600, 3), db, loose).known


def test_options_and_align(db):
    o = graspxfer.recognition.RecognitionOptions(
        num_threads=1,
        criterion=graspxfer.recognition.Criterion.nonrigid,
        align=graspxfer.recognition.AlignOptions(yaw_steps=6, flips=True),
    )
    assert o.align.yaw_steps == 6 and o.criterion == graspxfer.recognition.Criterion.nonrigid
    Y = (box(800, 9) - BOX_CENTRE) @ rot_z(1.0).T
    res = graspxfer.recognition.recognize(Y, db, o)
    assert res.category == "box" and res.threads == 1
    assert res.scores[1].score == res.scores[1].dissimilarity
    a = graspxfer.recognition.align(db[1], Y, graspxfer.recognition.AlignOptions(nonrigid=False))
    assert a.nonrigid is None and a.warp.kind == "rigid"
    assert a.rigid.scale == pytest.approx(1.0, abs=0.03)
    assert graspxfer.recognition.dissimilarity(Y, Y) == 0.0
    with pytest.raises(ValueError, match="unknown option 'yaw'"):
        graspxfer.recognition.AlignOptions(yaw=3)
    with pytest.raises(ValueError, match="cloud"):
        graspxfer.recognition.recognize(np.zeros((10, 2)), db)
    with pytest.raises(ValueError, match="no templates"):
        graspxfer.recognition.recognize(Y, graspxfer.TemplateDatabase())


def test_shape_signature_and_the_shape_term(db):
    Y = (box(800, 9) - BOX_CENTRE) @ rot_z(1.0).T
    a, b = graspxfer.recognition.shape_signature(Y), graspxfer.recognition.shape_signature(Y @ rot_z(2.0).T + 0.3)
    assert a.quantiles.shape == (64, 3) and a.points == 800 and a.radius == pytest.approx(0.02)
    assert graspxfer.recognition.shape_distance(a, b) < 1e-9  # free of pose
    assert graspxfer.recognition.shape_distance(a, graspxfer.recognition.shape_signature(rod(600, 3))) > 0.2
    o = graspxfer.recognition.RecognitionOptions(shape_weight=1.5, shape_radius=0.025, intrinsic_weight=0.0)
    res, plain = (
        graspxfer.recognition.recognize(Y, db, o),
        graspxfer.recognition.recognize(Y, db, graspxfer.recognition.RecognitionOptions(intrinsic_weight=0.0)),
    )
    assert res.category == plain.category == "box"
    for s, p in zip(res.scores, plain.scores):
        assert p.shape_distance == 0.0 and s.shape_distance > 0.0
        assert s.ranking == pytest.approx(
            (s.score - s.sampling_dissimilarity) / res.object_rms_radius + 1.5 * s.shape_distance, abs=1e-12
        )
    assert res.known == plain.known and res.normalized_score == plain.normalized_score
    with pytest.raises(ValueError, match="radius"):
        graspxfer.recognition.shape_signature(Y, radius=0.0)
    with pytest.raises(ValueError, match="shape_weight"):
        graspxfer.recognition.recognize(Y, db, graspxfer.recognition.RecognitionOptions(shape_weight=-1.0))
    with pytest.raises(ValueError, match="cloud"):
        graspxfer.recognition.shape_signature(np.full((20, 3), np.nan))


REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real" / "objects"
REAL_TEMPLATES = {
    "cups": "cups/ycb_065-e_cups.obj",
    "wrenches": "wrenches/workshop_adjustable_wrench_mesh_mm.ply",
    "clamps": "clamps/workshop_clamp_mesh_mm.ply",
    "pliers": "pliers/workshop_pliers_mesh_mm.ply",
}


def _real_mesh(rel: str):
    return graspxfer.io.read_mesh(str(REAL / rel), scale=1e-3 if rel.endswith("_mm.ply") else 1.0)


@pytest.mark.skipif(not REAL.is_dir(), reason=f"real object models absent ({REAL})")
def test_real_objects_are_never_put_in_a_wrong_category():
    """One template per category from a real mesh; every other real object, turned and flipped,
    is its own category or "unknown" (the full confusion matrix: benchmarks/eval_real_objects.py)."""
    db = graspxfer.TemplateDatabase()
    for cat, rel in REAL_TEMPLATES.items():
        X = graspxfer.io.sample_surface(_real_mesh(rel), 600, seed=1)
        db.add(graspxfer.Template(cat, rel, X - X.mean(axis=0)))
    others = sorted(
        str(p.relative_to(REAL))
        for p in REAL.glob("*/*")
        if p.suffix in (".obj", ".ply") and not p.name.endswith("_points_m.ply")
    )
    others = [o for o in others if o not in REAL_TEMPLATES.values()]
    assert len(others) >= 5
    known = 0
    for k, rel in enumerate(others):
        Y = graspxfer.io.sample_surface(_real_mesh(rel), 600, seed=100 + k)
        Y = Y @ (rot_z(1.3 * k + 0.4) @ (FLIP if k % 2 else np.eye(3))).T
        res = graspxfer.recognition.recognize(Y, db)
        assert res.category in (rel.split("/")[0], "unknown"), rel
        known += res.known
    assert known >= len(others) - 2


def test_canonical_form_and_the_intrinsic_score(db):
    # A half circle of radius 10 cm: geodesic end to end is the arc, not the chord.
    t = np.linspace(0, np.pi, 181)
    arc = np.c_[0.1 * np.cos(t), 0.1 * np.sin(t), np.zeros_like(t)]
    g = graspxfer.recognition.geodesic_distances(arc, neighbours=3)
    assert g.shape == (181, 181) and np.allclose(g, g.T) and np.all(np.diag(g) == 0)
    assert g[0, -1] == pytest.approx(0.1 * np.pi, abs=1e-4)
    assert np.linalg.norm(arc[0] - arc[-1]) == pytest.approx(0.2)
    # The canonical form unrolls the arc: its pairwise distances are the geodesic ones.
    f = graspxfer.recognition.canonical_form(arc, points=181, neighbours=3)
    assert f.shape == (181, 3) and np.abs(f.mean(axis=0)).max() < 1e-12
    assert np.ptp(f[:, 0]) == pytest.approx(0.1 * np.pi, rel=0.01)
    rec = graspxfer.recognition.Recognizer(db)
    assert np.array_equal(rec.canonical_form(0), graspxfer.recognition.canonical_form(db[0].cloud, points=200))
    with pytest.raises(IndexError):
        rec.canonical_form(len(db))
    Y = (box(800, 9) - BOX_CENTRE) @ rot_z(1.0).T
    res = graspxfer.recognition.recognize(Y, db)
    assert res.category == "box"
    for s in res.scores:
        extrinsic = (s.score - s.sampling_dissimilarity) / res.object_rms_radius
        assert s.ranking == pytest.approx(min(extrinsic, s.intrinsic_score), abs=1e-12)
    assert res.normalized_score == pytest.approx(
        min(min(s.normalized_score, max(0.0, s.intrinsic_score)) for s in res.scores), abs=1e-12
    )
    with pytest.raises(ValueError, match="intrinsic_weight"):
        graspxfer.recognition.recognize(Y, db, graspxfer.recognition.RecognitionOptions(intrinsic_weight=-1.0))
    with pytest.raises(ValueError, match="intrinsic_points"):
        graspxfer.recognition.recognize(Y, db, graspxfer.recognition.RecognitionOptions(intrinsic_points=3))
    with pytest.raises(ValueError, match="cloud"):
        graspxfer.recognition.canonical_form(np.full((20, 3), np.nan))
    with pytest.raises(ValueError, match="neighbours"):
        graspxfer.recognition.geodesic_distances(arc, neighbours=0)


def test_extra_starts_recognise_a_bent_one_view_manipulator():
    # The demo's toy manipulator 3 seen from one side (partial view, seed 0): its own template's three
    # best rigid fits all need a strongly bending warp (RMS strain 0.84) and lose to the wrench. The
    # extra starts (AlignOptions.extra_starts) try the next distinct rigid fits; one of them fits
    # with little bending and the manipulator wins. Fits that needed little bending are untouched.
    from graspxfer import demo, sim

    T_ct = sim.default_T_camera_table()
    templates = sim.make_demo(seed=0, n_per_category=0).templates
    obj = sim.make_test_object("toy_manipulator", 3, 0, view="partial", T_camera_table=T_ct)
    # With the templates' rigid-coverage floors the wrench's rigid fit covers too little of the
    # manipulator to call it a wrench, extra starts or not; without them the extra starts decide.
    c0 = demo.demo_config(T_ct)
    c0.recognition.align.extra_starts = 0
    assert (
        graspxfer.Planner(demo.demo_database(templates), graspxfer.Robot.fanuc_lr_mate_200id_7l(), c0)
        .plan(obj.cloud, obj.normals)
        .category
        == "toy_manipulator"
    )
    for t in templates:
        t.template.min_rigid_coverage = 0.0
    db = demo.demo_database(templates)
    plans = {}
    for extra, trigger in ((0, 0.5), (2, 0.5), (2, 1e9)):
        c = demo.demo_config(T_ct)
        c.recognition.align.extra_starts, c.recognition.align.extra_start_strain = extra, trigger
        planner = graspxfer.Planner(db, graspxfer.Robot.fanuc_lr_mate_200id_7l(), c)
        plans[extra, trigger] = planner.plan(obj.cloud, obj.normals)
    off, on, never = plans[0, 0.5], plans[2, 0.5], plans[2, 1e9]
    assert off.category == "wrench" and on.category == "toy_manipulator"
    by = {k: {s.category: s for s in p.recognition.scores} for k, p in (("off", off), ("on", on), ("never", never))}
    before, after = by["off"]["toy_manipulator"], by["on"]["toy_manipulator"]
    assert before.alignment.nonrigid_start < 3 <= after.alignment.nonrigid_start < 5
    assert before.strain > 0.5 > after.strain
    assert after.score < 0.75 * before.score  # D 13.6 -> 9.2 mm
    for cat, s in by["off"].items():
        assert by["never"][cat].score == s.score  # a trigger never reached changes nothing
        if s.strain <= 0.5:
            assert by["on"][cat].score == s.score and by["on"][cat].alignment.nonrigid_start < 3
    with pytest.raises(ValueError, match="extra_starts"):
        graspxfer.recognition.align(db[0], obj.cloud, graspxfer.recognition.AlignOptions(extra_starts=-1))
    with pytest.raises(ValueError, match="extra_start_strain"):
        graspxfer.recognition.align(
            db[0], obj.cloud, graspxfer.recognition.AlignOptions(extra_start_strain=float("nan"))
        )
