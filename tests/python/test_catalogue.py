"""A catalogue of many templates: the prepared Recognizer (bit for bit the convenience path), the
shortlist before full alignment, and batch evaluation on processes and Ray (the serial results)."""

from __future__ import annotations

import numpy as np
import pytest

import graspxfer
from graspxfer import batch, demo, sim


def same(a: graspxfer.recognition.RecognitionResult, b: graspxfer.recognition.RecognitionResult) -> None:
    assert (a.category, a.known, a.template_index, a.reason, a.aligned) == (
        b.category,
        b.known,
        b.template_index,
        b.reason,
        b.aligned,
    )
    assert (a.score, a.normalized_score, a.dissimilarity) == (b.score, b.normalized_score, b.dissimilarity)
    assert len(a.scores) == len(b.scores)
    for s, t in zip(a.scores, b.scores):
        assert (
            s.aligned,
            s.dissimilarity,
            s.rigid_dissimilarity,
            s.score,
            s.normalized_score,
            s.intrinsic_score,
            s.ranking,
            s.strain,
            s.descriptor_distance,
        ) == (
            t.aligned,
            t.dissimilarity,
            t.rigid_dissimilarity,
            t.score,
            t.normalized_score,
            t.intrinsic_score,
            t.ranking,
            t.strain,
            t.descriptor_distance,
        )
    probe = np.array([[0.01, 0.02, 0.0], [-0.03, 0.0, 0.01]])
    assert np.array_equal(a.warp.transform(probe), b.warp.transform(probe))


@pytest.fixture(scope="module")
def catalogue():
    """The 6 demo templates and a generated instance of each category (object frame): 12 templates."""
    db = demo.demo_database(sim.make_demo(seed=0, n_per_category=1).templates)
    for c in sim.CATEGORIES:
        for o in sim.make_test_set(c, 1, seed=50):
            T = np.linalg.inv(o.T_camera_object)
            db.add(
                graspxfer.Template(
                    c,
                    o.name,
                    np.ascontiguousarray(o.cloud @ T[:3, :3].T + T[:3, 3]),
                    np.ascontiguousarray(o.normals @ T[:3, :3].T),
                )
            )
    return db


@pytest.fixture(scope="module")
def objects():
    """Demo objects of seed 3, full and one-view clouds, of four categories."""
    full = sim.make_demo(seed=3, n_per_category=1).test_objects
    partial = sim.make_demo(seed=3, n_per_category=1, view="partial").test_objects
    return [np.ascontiguousarray(o.cloud) for o in (full[0], full[4], partial[1], partial[3])]


def test_the_recognizer_gives_the_convenience_paths_results_bit_for_bit(catalogue, objects):
    db = graspxfer.TemplateDatabase()
    for t in catalogue.templates[:6]:
        db.add(t)
    options = graspxfer.recognition.RecognitionOptions(num_threads=2)
    rec = graspxfer.recognition.Recognizer(db, options)
    assert len(rec) == 6 and len(rec.database) == 6 and rec.options.shortlist
    for cloud in objects:
        a, b = rec.recognize(cloud), graspxfer.recognition.recognize(cloud, db, options)
        same(a, b)
        assert a.aligned == 6  # 6 templates <= shortlist_min: exhaustive, as before the shortlist existed
    # Off is exhaustive too, on any catalogue.
    off = graspxfer.recognition.RecognitionOptions(num_threads=2, shortlist=False)
    r = graspxfer.recognition.Recognizer(catalogue, off).recognize(objects[0])
    assert r.aligned == len(catalogue) and all(s.aligned and s.descriptor_distance == 0 for s in r.scores)


def test_the_shortlist_aligns_the_nearest_and_classifies_as_exhaustive_recognition(catalogue, objects):
    on = graspxfer.recognition.RecognitionOptions(num_threads=2, shortlist_min=4, shortlist_margin=0.0)
    off = graspxfer.recognition.RecognitionOptions(num_threads=2, shortlist=False)
    short, full = graspxfer.recognition.Recognizer(catalogue, on), graspxfer.recognition.Recognizer(catalogue, off)
    for cloud in objects:
        a, b = short.recognize(cloud), full.recognize(cloud)
        assert a.aligned == 4 and b.aligned == len(catalogue)
        assert a.category == b.category
        aligned = [s for s in a.scores if s.aligned]
        left = [s for s in a.scores if not s.aligned]
        assert max(s.descriptor_distance for s in aligned) <= min(s.descriptor_distance for s in left)
        assert all(np.isinf(s.ranking) and np.isinf(s.normalized_score) for s in left)
        for s in aligned:  # an aligned template scores as in the exhaustive run
            assert s.ranking == b.scores[s.template_index].ranking
        assert a.seconds_shortlist > 0
    # The margin widens the list; a huge one aligns everything.
    wide = graspxfer.recognition.RecognitionOptions(num_threads=2, shortlist_min=1, shortlist_margin=1e9)
    assert graspxfer.recognition.Recognizer(catalogue, wide).recognize(objects[0]).aligned == len(catalogue)


def test_the_descriptor_does_not_depend_on_the_pose(catalogue, objects):
    rec = graspxfer.recognition.Recognizer(
        catalogue, graspxfer.recognition.RecognitionOptions(shortlist_min=1, num_threads=2)
    )
    X = objects[0]
    a, c = 1.3, np.cos(1.3)
    R = np.array([[c, -np.sin(a), 0], [np.sin(a), c, 0], [0, 0, 1.0]]) @ np.diag([1.0, -1.0, -1.0])
    Y = np.ascontiguousarray((X - X.mean(0)) @ R.T + [0.2, -0.1, 0.7])
    d0 = [s.descriptor_distance for s in rec.recognize(X).scores]
    d1 = [s.descriptor_distance for s in rec.recognize(Y).scores]
    np.testing.assert_allclose(d0, d1, atol=1e-6)


def test_shortlist_options_are_checked_and_round_trip_through_config_files(tmp_path, catalogue):
    with pytest.raises(ValueError, match="shortlist_min"):
        graspxfer.recognition.Recognizer(catalogue, graspxfer.recognition.RecognitionOptions(shortlist_min=0))
    with pytest.raises(ValueError, match="shortlist_margin"):
        graspxfer.recognition.Recognizer(
            catalogue, graspxfer.recognition.RecognitionOptions(shortlist_margin=float("nan"))
        )
    with pytest.raises(ValueError, match="database"):
        graspxfer.recognition.Recognizer(graspxfer.TemplateDatabase())
    c = graspxfer.PlannerConfig()
    assert (c.recognition.shortlist, c.recognition.shortlist_min, c.recognition.shortlist_margin) == (True, 8, 0.05)
    c.recognition.shortlist, c.recognition.shortlist_min, c.recognition.shortlist_margin = False, 3, 0.25
    for ext in ("json", "yaml"):
        c.save(str(tmp_path / f"c.{ext}"))
        d = graspxfer.PlannerConfig.load(str(tmp_path / f"c.{ext}"))
        assert (d.recognition.shortlist, d.recognition.shortlist_min, d.recognition.shortlist_margin) == (
            False,
            3,
            0.25,
        )
    p = graspxfer.Planner(catalogue, graspxfer.Robot.fanuc_lr_mate_200id_7l(), d)
    assert len(p.recognizer) == len(catalogue) and p.recognizer.options.shortlist_min == 3


def test_batch_rejects_bad_executors_and_worker_counts():
    with pytest.raises(batch.ExecutorError, match="executor"):
        batch.run_batch(demo._demo_state, (), demo._demo_object, [1], executor="dask")
    with pytest.raises(batch.ExecutorError, match="workers"):
        batch.run_batch(demo._demo_state, (), demo._demo_object, [1], executor="process", workers=0)
    with pytest.raises(batch.ExecutorError, match="ray_address"):
        batch.run_batch(demo._demo_state, (), demo._demo_object, [1], executor="serial", ray_address="auto")
    assert batch.run_batch(demo._demo_state, (), demo._demo_object, []) == []


@pytest.fixture(scope="module")
def serial_demo():
    return demo.result_records(demo.run_demo(n_per_category=1, seed=2, threads=1))


def test_the_demo_on_local_processes_gives_the_serial_results(serial_demo):
    res = demo.run_demo(n_per_category=1, seed=2, executor="process", workers=2)
    assert demo.result_records(res) == serial_demo


def test_the_demo_on_ray_gives_the_serial_results(serial_demo):
    pytest.importorskip("ray", reason="Ray not installed (pip install 'graspxfer[cluster]')")
    res = demo.run_demo(n_per_category=1, seed=2, executor="ray", workers=2)
    assert demo.result_records(res) == serial_demo
