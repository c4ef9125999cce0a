"""Regression tests for issue 14 (hardening), the values: out-of-range coordinates, config values,
template clouds, normals and input sizes given through the Python API or a config file.

Each test names the finding it covers. Cases that crashed or hung the process before the fix run
in a child process with a timeout (hardening_helpers.in_child), so a regression fails the test
instead of killing pytest.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import graspxfer
from hardening_helpers import box, config_tree, expect_child_raises

# ---------------------------------------------------------------------------- 3: huge coordinates


@pytest.mark.parametrize(
    "call",
    [
        "graspxfer.recognition.canonical_form(X, 50)",
        "graspxfer.Template('c', 'n', X)",
        "graspxfer.quality.evaluate_grasps(X, N, [graspxfer.Grasp(np.eye(4), 0.05, 'g')])",
        "graspxfer.recognition.recognize(X, db)",
        "graspxfer.recognition.Recognizer(db).recognize(X)",
        "planner.plan(X)",
        # The perception steps skip non-finite rows (missing returns) but refuse finite ones beyond
        # float range: PCL's kd-tree asserted on them and aborted the process (found by sweeping
        # every public function with hostile arguments).
        "graspxfer.perception.segment(X)",
        "graspxfer.perception.segment(Y, background=X)",
        "graspxfer.perception.lccp(X, 0.005, graspxfer.perception.SegmentationConfig())",
        "graspxfer.perception.voxel_grid(X, 0.01)",
        "graspxfer.perception.remove_outliers(X, 8, 1.0)",
        "graspxfer.perception.remove_plane(X)",
        "graspxfer.perception.remove_background(Y, X, 0.01)",
    ],
)
def test_f3_coordinates_beyond_float_range(call):
    setup = """
rng = np.random.default_rng(0)
Y = rng.uniform(-0.05, 0.05, (200, 3))
X = Y * 1e300
N = Y / np.linalg.norm(Y, axis=1, keepdims=True)
db = graspxfer.TemplateDatabase([graspxfer.Template('c', 'n', Y, None, [graspxfer.Grasp(np.eye(4), 0.05, 'g')])])
planner = graspxfer.Planner(db, graspxfer.Robot.fanuc_lr_mate_200id_7l())
"""
    out = expect_child_raises(setup, call, "ValueError")
    assert "1e9 m" in out or "within" in out


def test_f3_a_scene_with_holes_and_one_point_beyond_range_names_that_point():
    rng = np.random.default_rng(1)
    scene = rng.uniform(-0.2, 0.2, (500, 3))
    scene[::7] = np.nan  # missing returns: skipped, as before
    graspxfer.perception.segment(scene)
    scene[123] = [0.1, 4e38, 0.2]
    with pytest.raises(ValueError, match=r"scene: point 123 is out of range .*1e9 m"):
        graspxfer.perception.segment(scene)


def test_a_list_of_grasps_holding_something_else_is_a_type_error_naming_the_item():
    Y = box()
    N = Y / np.linalg.norm(Y, axis=1, keepdims=True)
    with pytest.raises(TypeError, match=r"grasps\[1\]: expected a graspxfer.Grasp, got ndarray"):
        graspxfer.quality.evaluate_grasps(Y, N, [graspxfer.Grasp(np.eye(4), 0.05, "g"), np.eye(4)])


@pytest.mark.parametrize(
    "tags, match",
    [(5, r"tags: expected a list of strings, got int"), ([1, 2], r"tags\[0\]: expected a string, got int")],
)
def test_grasp_tags_of_the_wrong_kind_are_a_type_error_naming_them(tags, match):
    with pytest.raises(TypeError, match=match):
        graspxfer.Grasp(np.eye(4), 0.05, "g", tags=tags)
    assert graspxfer.Grasp(np.eye(4), 0.05, "g", tags=("a", "b")).tags == ["a", "b"]


def test_random_configuration_seed_and_search_qualities_name_what_is_wrong():
    robot = graspxfer.Robot.fanuc_lr_mate_200id_7l()
    with pytest.raises(ValueError, match=r"seed: expected an integer in \[0, 2\*\*64\), got -1"):
        robot.random_configuration(-1)
    with pytest.raises(TypeError, match=r"seed: expected an integer, got 1.5"):
        robot.random_configuration(1.5)
    q = robot.random_configuration(np.int64(3))  # numpy integers are integers
    np.testing.assert_array_equal(q, robot.random_configuration(3))
    with pytest.raises(TypeError, match=r"qualities\[1\]: expected a GraspQuality or a number, got str"):
        graspxfer.orientation_search.search_orientations(
            [graspxfer.Grasp(np.eye(4), 0.03, "g")] * 2, [0.5, "x"], np.eye(4), robot
        )


def test_f3_limit_is_generous():
    graspxfer.Template("c", "n", box() + 1e5)  # 100 km away: still accepted


# ---------------------------------------------------------------------------- 10: config values


@pytest.mark.parametrize(
    "key,value",
    [
        ("num_threads", 4294967332),
        ("num_threads", 2**64 - 1),
        ("ik.max_iterations", 2**40),
        ("recognition.align.fine_points", -1),
        ("recognition.align.beta", -1),
        ("recognition.align.lambda", -1),
        ("recognition.align.keep", -1),
        ("recognition.align.w", 1),
        ("quality.friction_cone_edges", 2),
        ("orientation_search.max_candidates", -1),
        ("ik.position_tolerance", 0),
        ("recognition.intrinsic_points", 3),
        ("recognition.shortlist_min", 0),
        ("recognition.shortlist_margin", -0.5),
    ],
)
@pytest.mark.parametrize("ext", ["json", "yaml"])
def test_f10_config_values_fail_at_load_naming_file_and_key(tmp_path, key, value, ext):
    parts = key.split(".")
    p = tmp_path / f"cell.{ext}"
    if ext == "json":
        p.write_text(json.dumps(config_tree(key, value)))
    else:
        text, indent = "", ""
        for k in parts[:-1]:
            text += f"{indent}{k}:\n"
            indent += "  "
        p.write_text(text + f"{indent}{parts[-1]}: {value}\n")
    with pytest.raises(graspxfer.ConfigError) as e:
        graspxfer.PlannerConfig.load(p)
    assert "cell." + ext in str(e.value) and parts[-1] in str(e.value)


def test_f10_validate_rejects_nonsense_set_from_python():
    cfg = graspxfer.PlannerConfig()
    cfg.validate()
    cfg.recognition.align.fine_points = -1
    with pytest.raises(ValueError, match="fine_points"):
        cfg.validate()


def test_f10_manifest_schema_version_does_not_wrap(tmp_path):
    db = tmp_path / "db"
    graspxfer.TemplateDatabase([graspxfer.Template("c", "n", box())]).save(db)
    for v in (2**64 - 1, 2**32 + 1):
        m = json.loads((db / "templates.json").read_text())
        m["schema_version"] = v
        (db / "templates.json").write_text(json.dumps(m))
        with pytest.raises(graspxfer.ConfigError, match="schema_version"):
            graspxfer.TemplateDatabase.load(db)


def test_f10_defaults_and_saved_configs_still_load(tmp_path):
    cfg = graspxfer.PlannerConfig()
    for ext in ("json", "yaml"):
        cfg.save(tmp_path / f"c.{ext}")
        graspxfer.PlannerConfig.load(tmp_path / f"c.{ext}").validate()


# ---------------------------------------------------------------------------- 13: templates


def test_f13_template_rejects_what_load_rejects():
    with pytest.raises(ValueError, match="coincide"):
        graspxfer.Template("c", "n", np.tile([[0.1, 0.2, 0.3]], (30, 1)))
    with pytest.raises(ValueError, match="coincide"):  # distinct in float64, equal in float32
        graspxfer.Template("c", "n", np.tile([[0.1, 0.2, 0.3]], (30, 1)) + np.arange(30)[:, None] * 1e-12)


# ---------------------------------------------------------------------------- 15: smaller ones


def test_f15_normals_checked():
    X = box(200)
    N = X / np.linalg.norm(X, axis=1, keepdims=True)
    g = [graspxfer.Grasp(np.eye(4), 0.05, "g")]
    graspxfer.quality.evaluate_grasps(X, N, g)
    for bad in (N * 2.0, N * np.nan, N * 0):
        with pytest.raises(ValueError, match="normals"):
            graspxfer.quality.evaluate_grasps(X, bad, g)
    db = graspxfer.TemplateDatabase([graspxfer.Template("c", "n", X, None, g)])
    planner = graspxfer.Planner(db, graspxfer.Robot.fanuc_lr_mate_200id_7l())
    with pytest.raises(ValueError, match="normals"):
        planner.plan(X, N * 3.0)


def test_f15_complex_arrays_rejected():
    with pytest.raises(ValueError, match="complex"):
        graspxfer.Template("c", "n", box().astype(complex))


def test_f15_plan_size_limit():
    X = box(200)
    db = graspxfer.TemplateDatabase([graspxfer.Template("c", "n", X, None, [graspxfer.Grasp(np.eye(4), 0.05, "g")])])
    planner = graspxfer.Planner(db, graspxfer.Robot.fanuc_lr_mate_200id_7l())
    with pytest.raises(ValueError, match="at most"):
        planner.plan(np.zeros((200001, 3)))


def test_identical_points_are_called_identical_not_kilometres():
    db = graspxfer.TemplateDatabase([graspxfer.Template("c", "n", box())])
    same = np.tile([[0.1, 0.2, 0.6]], (50, 1))
    with pytest.raises(ValueError, match="the same point") as e:
        graspxfer.recognition.recognize(same, db)
    assert "kilometres" not in str(e.value)
