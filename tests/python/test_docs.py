"""Documentation a cell integrator reads instead of the source (issue 15): every options field has a
docstring (from its C++ header comment), examples/cell.yaml sets and explains every config field,
and the plan JSON says its units."""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import _core
from graspxfer.planner import config_to_dict, config_yaml, field_doc

ROOT = Path(__file__).resolve().parents[2]


def bound_classes():
    seen, out = set(), []

    def visit(mod):
        for name in dir(mod):
            obj = getattr(mod, name)
            if inspect.ismodule(obj) and obj.__name__.startswith("graspxfer._core") and obj not in seen:
                seen.add(obj)
                visit(obj)
            elif inspect.isclass(obj) and obj not in seen and obj.__module__.startswith("graspxfer"):
                seen.add(obj)
                out.append(obj)

    visit(_core)
    return out


def options_classes():
    """Every bound options struct: a class named *Options / *Config, or the gripper model, with
    writable fields."""
    return [
        c
        for c in bound_classes()
        if (c.__name__.endswith(("Options", "Config")) or c.__name__ in ("GripperModel", "GripperPart"))
        and any(isinstance(v, property) and v.fset is not None for v in vars(c).values())
    ]


def test_every_options_field_has_a_docstring():
    classes = options_classes()
    names = {c.__name__ for c in classes}
    assert {
        "QualityOptions",
        "OrientationSearchOptions",
        "PlannerConfig",
        "RecognitionOptions",
        "SegmentationConfig",
        "GripperModel",
    } <= names, names
    empty = [
        f"{c.__name__}.{k}"
        for c in classes
        for k, v in vars(c).items()
        if isinstance(v, property) and v.fset is not None and not (v.__doc__ or "").strip()
    ]
    assert not empty, f"fields without a docstring: {empty}"
    # the header comment is the source
    assert "contact patch" in graspxfer.quality.QualityOptions.contact_depth.__doc__
    assert "fingertips" in graspxfer.orientation_search.OrientationSearchOptions.min_tip_reach.__doc__


def test_generated_docs_match_the_headers():
    r = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "gen_option_docs.py"), "--check"], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr


def flat_keys(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from flat_keys(v, f"{prefix}{k}.")
        else:
            yield prefix + k


def test_cell_yaml_sets_and_explains_every_field():
    path = ROOT / "examples" / "cell.yaml"
    cfg = graspxfer.PlannerConfig.load(path)
    text = path.read_text()
    import re

    keys_in_file = set()
    stack: list[tuple[int, str]] = []
    for line in text.splitlines():
        m = re.match(r"^( *)([A-Za-z_][\w]*):", line)
        if not m:
            continue
        indent = len(m.group(1))
        while stack and stack[-1][0] >= indent:
            stack.pop()
        keys_in_file.add(".".join([s for _, s in stack] + [m.group(2)]))
        stack.append((indent, m.group(2)))
    every = set(flat_keys(config_to_dict(graspxfer.PlannerConfig())))
    assert every <= keys_in_file, f"examples/cell.yaml lacks {sorted(every - keys_in_file)}"
    # every key has its comment line above it (the file is config_yaml's output)
    lines = text.splitlines()
    undocumented = [
        ln
        for i, ln in enumerate(lines)
        if re.match(r"^ *[A-Za-z_]\w*:", ln) and not (i and lines[i - 1].lstrip().startswith("#"))
    ]
    assert len(undocumented) <= 3, undocumented
    # it is the demo cell: its camera pose is a real one, not the identity
    assert not np.allclose(np.asarray(cfg.T_base_camera), np.eye(4))


def test_config_yaml_round_trips(tmp_path):
    cfg = graspxfer.PlannerConfig()
    cfg.quality.contact_depth = 0.0031
    cfg.orientation_search.num_rotations = 24
    (tmp_path / "c.yaml").write_text(config_yaml(cfg))
    back = graspxfer.PlannerConfig.load(tmp_path / "c.yaml")
    assert config_to_dict(back) == config_to_dict(cfg)
    assert field_doc("QualityOptions", "contact_depth")


def test_plan_json_names_units_and_one_meaning_per_name():
    from graspxfer import demo, sim

    db = demo.demo_database([sim.make_template("cup")])
    T_ct = sim.default_T_camera_table()
    planner = graspxfer.Planner(db, graspxfer.Robot.fanuc_lr_mate_200id_7l(), demo.demo_config(T_ct))
    obj = sim.make_object("cup", 1)
    view, normals = sim.sense_mesh(obj.mesh, obj.T_table_object, view="full", T_camera_table=T_ct)
    plan = planner.plan(view, normals)
    j = json.loads(plan.to_json())
    rec = j["recognition"]
    assert "normalized_score" not in rec  # per template only
    chosen = rec["scores"][rec["template_index"]]
    assert rec["template_normalized_score"] == pytest.approx(chosen["normalized_score"])
    assert rec["known_score"] == pytest.approx(plan.recognition.normalized_score)
    assert rec["known_score"] <= rec["template_normalized_score"] + 1e-12
    if plan.ok():
        c = j["chosen"]
        assert len(c["joints_rad"]) == 6 and "joints" not in c
        np.testing.assert_allclose(c["joints_rad"], np.asarray(plan.joints))
        assert c["width_m"] == pytest.approx(plan.grasp.width)
    assert "timings_s" in j and j["schema"] == "graspxfer.plan/2"
    doc = (ROOT / "docs" / "plan_json.md").read_text()
    for key in (
        "known_score",
        "template_normalized_score",
        "joints_rad",
        "width_m",
        "intrinsic_score",
        "timings_s",
        "backoff_m",
        "rotation_about_axis_rad",
    ):
        assert f"`{key}`" in doc, key


def test_config_command_writes_a_documented_loadable_file(tmp_path, capsys):
    from graspxfer import cli

    T = np.eye(4)
    T[:3, 3] = [0.4, 0.1, 0.8]
    assert (
        cli.main(["config", "--T-base-camera", " ".join(map(str, T.reshape(-1))), "--out", str(tmp_path / "c.yaml")])
        == 0
    )
    cfg = graspxfer.PlannerConfig.load(tmp_path / "c.yaml")
    np.testing.assert_allclose(np.asarray(cfg.T_base_camera), T)
    text = (tmp_path / "c.yaml").read_text()
    assert "# points within this of a jaw's first point along the axis form its contact patch" in text
    defaults = config_to_dict(graspxfer.PlannerConfig())
    got = config_to_dict(cfg)
    got.pop("T_base_camera"), defaults.pop("T_base_camera")
    assert got == defaults
