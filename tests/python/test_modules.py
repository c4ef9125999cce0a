"""The extension's layout: every pipeline stage is a real submodule of graspxfer._core, its Python
front-end module re-exports it, and the root holds only the shared core types."""

from __future__ import annotations

import importlib
import inspect
import pickle

import numpy as np
import pytest

import graspxfer
from graspxfer import _core

STAGES = (
    "cpd",
    "io",
    "perception",
    "templates",
    "recognition",
    "transfer",
    "completion",
    "quality",
    "collision",
    "orientation_search",
    "kinematics",
    "arm",
    "planner",
)
ROOT = {
    "AffineWarp",
    "ComposedWarp",
    "ConfigError",
    "Error",
    "FileFormatError",
    "Grasp",
    "NonrigidWarp",
    "RigidWarp",
    "UnknownOptionError",
    "Warp",
    "compose",
}


@pytest.mark.parametrize("stage", STAGES)
def test_each_stage_is_a_submodule_the_front_end_reexports(stage):
    sub = getattr(_core, stage)
    assert inspect.ismodule(sub) and sub.__name__ == f"graspxfer._core.{stage}"
    assert sub.__doc__
    front = importlib.import_module(f"graspxfer.{stage}")
    bound = {n for n in dir(sub) if not n.startswith("_")}
    # Every bound name of the stage is reachable from its front-end module ...
    missing = sorted(n for n in bound if not hasattr(front, n))
    assert not missing, f"graspxfer.{stage} lacks {missing}"
    # ... and every class the front end exports from the extension lives in that stage (or the root).
    for name in getattr(front, "__all__", []):
        obj = getattr(front, name)
        mod = getattr(obj, "__module__", None)
        if inspect.isclass(obj) and mod and mod.startswith("graspxfer._core"):
            assert mod in (f"graspxfer._core.{stage}", "graspxfer._core"), (stage, name, mod)


def test_the_root_holds_only_the_core_types():
    public = {n for n in dir(_core) if not n.startswith("_") and not inspect.ismodule(getattr(_core, n))}
    assert public == ROOT
    assert {n for n in dir(_core) if inspect.ismodule(getattr(_core, n))} == set(STAGES)
    # The package's top level still offers the everyday names (the whole curated list: test_surface.py).
    for name in (
        "Planner",
        "PlannerConfig",
        "Robot",
        "Template",
        "TemplateDatabase",
        "UnknownOptionError",
    ):
        assert name in graspxfer.__all__ and hasattr(graspxfer, name)
    with pytest.raises(graspxfer.UnknownOptionError, match="no_such_field"):
        graspxfer.quality.QualityOptions(no_such_field=1)
    # one family: caught as the library's own error, and as what Python raises for a bad keyword
    for family in (graspxfer.Error, TypeError, ValueError):
        with pytest.raises(family, match="no_such_field"):
            graspxfer.quality.QualityOptions(no_such_field=1)


def test_grasp_pickles_exactly_and_checks_what_it_unpickles():
    c, s = np.cos(0.4), np.sin(0.4)
    T = np.array([[c, -s, 0, 0.01], [s, c, 0, 0.02], [0, 0, 1, 0.03], [0, 0, 0, 1]])
    g = graspxfer.Grasp("rim", T, 0.05, ["task: pour"])
    back = pickle.loads(pickle.dumps(g))
    assert (back.name, back.width, back.tags) == ("rim", 0.05, ["task: pour"])
    np.testing.assert_array_equal(back.pose, T)
    with pytest.raises(ValueError, match="Grasp: bad pickled state"):
        graspxfer.Grasp.__new__(graspxfer.Grasp).__setstate__(("rim", T))


def test_template_pickles_exactly_and_checks_what_it_unpickles():
    # A template crosses process boundaries (graspxfer.batch's process executor sends them).
    rng = np.random.default_rng(3)
    cloud = rng.normal(size=(40, 3)) * 0.03
    normals = cloud / np.linalg.norm(cloud, axis=1, keepdims=True)
    g = graspxfer.Grasp("side", np.eye(4), 0.04)
    t = graspxfer.Template("cup", "cup_a", cloud, normals, [g])
    back = pickle.loads(pickle.dumps(t))
    assert (back.category, back.name, [x.name for x in back.grasps]) == ("cup", "cup_a", ["side"])
    np.testing.assert_array_equal(back.cloud, cloud)
    np.testing.assert_array_equal(back.normals, normals)
    bad = (t.category, t.name, cloud, normals[:10], [g])  # normals of another count
    with pytest.raises(ValueError, match="unpickled template"):
        graspxfer.Template.__new__(graspxfer.Template).__setstate__(bad)
    with pytest.raises(ValueError, match="Template: bad pickled state"):
        graspxfer.Template.__new__(graspxfer.Template).__setstate__(("cup", "cup_a"))
