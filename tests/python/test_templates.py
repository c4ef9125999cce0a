"""Templates and the template database from Python: round trip, teaching, validation errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import graspxfer


def sphere(n: int, r: float, seed: int) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return r * v / np.linalg.norm(v, axis=1, keepdims=True)


def rot(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def pose(R: np.ndarray, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def make_db() -> graspxfer.TemplateDatabase:
    db = graspxfer.TemplateDatabase()
    for k, (cat, name) in enumerate([("cup", "mug_a"), ("cup", "mug b"), ("ball", "ball")]):
        X = sphere(100, 0.04 + 0.005 * k, k)
        grasps = [
            graspxfer.Grasp("top", pose(rot([1, 2, 3], 0.5 + k), [0, 0, 0.04]), 0.03, ["task: handover"]),
            graspxfer.Grasp("side", pose(rot([0, 1, 0], 1.0), [0.04, 0, 0]), 0.05),
        ]
        db.add(graspxfer.Template(cat, name, X, X / np.linalg.norm(X, axis=1, keepdims=True), grasps))
    return db


def test_round_trip_is_exact(tmp_path: Path):
    db = make_db()
    db.save(str(tmp_path / "db"))
    back = graspxfer.TemplateDatabase.load(str(tmp_path / "db"))
    assert len(back) == 3 and back.categories == ["cup", "ball"]
    for a, b in zip(db.templates, back.templates):
        assert (a.name, a.category) == (b.name, b.category)
        np.testing.assert_allclose(a.cloud, b.cloud, atol=1e-8)  # float32 on disk
        np.testing.assert_allclose(a.normals, b.normals, atol=1e-7)
        for ga, gb in zip(a.grasps, b.grasps):
            assert (ga.name, ga.width, ga.tags) == (gb.name, gb.width, gb.tags)
            np.testing.assert_allclose(ga.pose, gb.pose, atol=1e-15)
    manifest = json.loads((tmp_path / "db" / "templates.json").read_text())
    assert manifest["schema_version"] == graspxfer.templates.TEMPLATE_SCHEMA_VERSION == 1
    assert manifest["templates"][0]["grasps"][0]["tags"] == ["task: handover"]
    assert back.find("mug b") == 1 and back[-1].name == "ball"


def test_hand_edited_manifest_errors_name_the_field(tmp_path: Path):
    d = tmp_path / "db"
    make_db().save(str(d))
    text = (d / "templates.json").read_text()
    m = json.loads(text)
    m["templates"][1]["grasps"][0]["width"] = -0.02
    (d / "templates.json").write_text(json.dumps(m))
    with pytest.raises(
        graspxfer.ConfigError, match=r"templates\.json: templates\[1\]\.grasps\[0\]\.width: must be positive"
    ):
        graspxfer.TemplateDatabase.load(str(d))
    m = json.loads(text)
    m["templates"][0]["grasps"][1]["rotation"][0] = [1.0, 0.5, 0.0]
    (d / "templates.json").write_text(json.dumps(m))
    with pytest.raises(graspxfer.ConfigError, match=r"templates\[0\]\.grasps\[1\]\.rotation: not a rotation"):
        graspxfer.TemplateDatabase.load(str(d))
    m = json.loads(text)
    m["schema_version"] = 99
    (d / "templates.json").write_text(json.dumps(m))
    with pytest.raises(graspxfer.ConfigError, match="schema_version"):
        graspxfer.TemplateDatabase.load(str(d))
    m = json.loads(text)
    m["templates"][2]["cloud"] = "gone.pcd"
    (d / "templates.json").write_text(json.dumps(m))
    with pytest.raises(graspxfer.FileFormatError, match="gone.pcd"):
        graspxfer.TemplateDatabase.load(str(d))
    with pytest.raises(graspxfer.Error):
        graspxfer.TemplateDatabase.load(str(tmp_path / "nothing"))


def test_teaching_in_camera_and_base_frames(tmp_path: Path):
    cam = sphere(80, 0.05, 4) + [0.1, 0.0, 0.7]
    T_camera_grasp = pose(rot([0, 0, 1], 0.3), [0.1, 0.0, 0.65])
    t = graspxfer.teach_template("ball", "b", cam, [graspxfer.Grasp("g", T_camera_grasp, 0.04)])
    np.testing.assert_allclose(t.cloud.mean(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(t.grasps[0].position, T_camera_grasp[:3, 3] - cam.mean(axis=0), atol=1e-15)
    assert np.all(np.einsum("ij,ij->i", t.normals, -cam) > 0)  # normals face the camera
    T_base_camera = pose(rot([1, -1, 0.5], 2.0), [0.4, -0.2, 1.0])
    tb = graspxfer.teach_template(
        "ball", "b", cam, [graspxfer.Grasp("g", T_base_camera @ T_camera_grasp, 0.04)], T_base_camera=T_base_camera
    )
    np.testing.assert_allclose(tb.grasps[0].pose, t.grasps[0].pose, atol=1e-14)


def test_invalid_input_raises_value_error():
    with pytest.raises(ValueError, match="pose"):
        graspxfer.Grasp("g", np.diag([1.0, 1.0, -1.0, 1.0]), 0.03)
    with pytest.raises(ValueError, match="width"):
        graspxfer.Grasp("g", np.eye(4), 0.0)
    with pytest.raises(ValueError, match=r"cloud: expected shape \(N, 3\)"):
        graspxfer.Template("c", "n", np.zeros((10, 2)))
    with pytest.raises(ValueError, match="at least 20 points"):
        graspxfer.Template("c", "n", sphere(10, 0.05, 0))
    db = make_db()
    with pytest.raises(ValueError, match="already in the database"):
        db.add(db[0])
