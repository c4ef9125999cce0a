"""The Python surface (issue 30): every binding submodule sets its own __all__ and its front-end
module re-exports it once; the top level is a short curated list; every other name the top level
used to re-export still resolves there, with one DeprecationWarning that names its new home."""

from __future__ import annotations

import importlib
import inspect
import subprocess
import sys
import warnings

import pytest

import graspxfer
from graspxfer import _core

SUBMODULES = {
    "arm",
    "cell",
    "collision",
    "completion",
    "cpd",
    "grippers",
    "io",
    "kinematics",
    "orientation_search",
    "perception",
    "planner",
    "quality",
    "recognition",
    "templates",
    "transfer",
}
CURATED = SUBMODULES | {
    "ConfigError",
    "Error",
    "FileFormatError",
    "Grasp",
    "GraspPlan",
    "GraspSource",
    "GripperModel",
    "MissingDependencyError",
    "PlanStatus",
    "Planner",
    "PlannerConfig",
    "Robot",
    "ScenePlan",
    "Template",
    "TemplateDatabase",
    "UnknownOptionError",
    "teach_template",
    "__version__",
}
# Every other name graspxfer 0.2.0 had at its top level, by the submodule that is its home now. Written
# out on purpose: these are the deprecated aliases users may rely on until 0.3.
MOVED_BY_HOME = {
    "collision": ["CollisionScene", "CollisionSceneOptions", "GripperPart", "KeepOutBox", "Obstacle"],
    "completion": [
        "CompletedObject",
        "CompletionOptions",
        "PoseRefinement",
        "PoseRefinementOptions",
        "SampledGrasps",
        "SamplingOptions",
        "SupportModel",
        "VisibilityOptions",
        "complete_object",
        "is_single_view",
        "refine_grasp_pose",
        "sample_grasps",
        "support_completion",
        "visible_points",
    ],
    "cpd": ["AffineWarp", "ComposedWarp", "NonrigidWarp", "RigidWarp", "Warp", "compose"],
    "planner": ["CandidateGrasp", "RankBy", "UnknownObjects"],
    "quality": [
        "GraspEvaluator",
        "GraspQuality",
        "QualityOptions",
        "QualityStatus",
        "evaluate_grasp",
        "evaluate_grasps",
    ],
    "recognition": [
        "AlignOptions",
        "AlignResult",
        "Criterion",
        "RecognitionOptions",
        "RecognitionResult",
        "Recognizer",
        "ShapeSignature",
        "TemplateScore",
        "align",
        "calibrate_rigid_coverage",
        "canonical_form",
        "cloud_diameter",
        "dissimilarity",
        "geodesic_distances",
        "recognize",
        "shape_distance",
        "shape_signature",
    ],
    "templates": ["TEMPLATE_SCHEMA_VERSION"],
    "transfer": ["TransferredGrasp", "transfer_grasps"],
}
MOVED = {name: home for home, names in MOVED_BY_HOME.items() for name in names}
# Top-level names of 0.2.0 renamed since: old name -> (home, new name).
RENAMED = {
    "RefinementOptions": ("orientation_search", "OrientationSearchOptions"),
    "RefinementResult": ("orientation_search", "OrientationSearchResult"),
    "RefinementStatus": ("orientation_search", "OrientationSearchStatus"),
    "refine_orientation": ("orientation_search", "search_orientations"),
}
# The front-end modules of the binding stages, and what each adds to the stage's own __all__.
STAGES = {
    "arm": set(),
    "collision": set(),
    "completion": set(),
    "cpd": {"AffineWarp", "ComposedWarp", "NonrigidWarp", "RigidWarp", "Warp", "compose"},
    "io": {
        "DepthFrame",
        "default_mesh_scale",
        "mesh_cloud",
        "mesh_signed_volume",
        "read_camera_matrix",
        "read_depth",
        "read_depth_cloud",
        "read_depth_frame",
        "read_rgb",
        "stable_pose",
        "write_depth_png",
    },
    "kinematics": {"FANUC_LR_MATE_200ID_7L_URDF", "ROBOTS_DIR"},
    "perception": set(),
    "planner": {"config_from_dict", "config_to_dict", "config_yaml", "field_doc"},
    "quality": set(),
    "recognition": set(),
    "orientation_search": set(),
    "templates": {"Grasp"},
    "transfer": set(),
}


def test_the_top_level_all_is_the_curated_set():
    assert len(graspxfer.__all__) == len(set(graspxfer.__all__))
    assert set(graspxfer.__all__) == CURATED
    assert not CURATED & set(MOVED)
    # 0.2.0's top level was exactly these two lists
    assert len(CURATED) + len(MOVED) + len(RENAMED) == 91


def test_dir_shows_the_curated_names_only():
    # (and the submodules other tests imported: sim, demo, ...)
    public = {n for n in dir(graspxfer) if not n.startswith("_") and not inspect.ismodule(getattr(graspxfer, n))}
    assert public == CURATED - SUBMODULES - {"__version__"}
    assert CURATED <= set(dir(graspxfer))
    importlib.import_module("graspxfer.report")
    assert "report" in dir(graspxfer)


def test_star_import_gives_only_the_curated_names():
    names: dict = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no deprecated alias is touched on the way
        exec("from graspxfer import *", names)
    assert set(names) - {"__builtins__"} == CURATED


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_each_stage_module_reexports_its_bindings_all(stage):
    sub = getattr(_core, stage)
    front = importlib.import_module(f"graspxfer.{stage}")
    # the binding lists its public names, sorted, once
    bound = sorted(n for n in dir(sub) if not n.startswith("_") and not inspect.ismodule(getattr(sub, n)))
    assert list(sub.__all__) == bound
    # the front end: the binding's names plus its own Python-level ones, each once
    assert len(front.__all__) == len(set(front.__all__))
    assert set(front.__all__) == set(sub.__all__) | STAGES[stage]
    for name in sub.__all__:
        assert getattr(front, name) is getattr(sub, name), (stage, name)


def test_the_roots_all_lists_the_core_types():
    names = {n for n in _core.__all__ if not inspect.ismodule(getattr(_core, n))}
    assert names == {"ConfigError", "Error", "FileFormatError", "Grasp", "UnknownOptionError"} | set(
        MOVED_BY_HOME["cpd"]
    )
    # the warps and compose have their home in cpd (a registration returns them)
    for name in MOVED_BY_HOME["cpd"]:
        assert graspxfer.cpd.__dict__[name] is getattr(_core, name)


@pytest.mark.parametrize("module", sorted(SUBMODULES))
def test_every_name_of_a_submodules_all_is_reachable(module):
    mod = importlib.import_module(f"graspxfer.{module}")
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert not missing, f"graspxfer.{module}.__all__ names {missing}, which it lacks"
    names: dict = {}
    exec(f"from graspxfer.{module} import *", names)
    assert set(names) - {"__builtins__"} == set(mod.__all__)


@pytest.mark.parametrize("name", sorted(MOVED))
def test_an_old_top_level_name_still_works_with_one_deprecation_warning(name):
    home = f"graspxfer.{MOVED[name]}"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obj = getattr(graspxfer, name)
    assert obj is getattr(importlib.import_module(home), name)
    assert [w.category for w in caught] == [DeprecationWarning]
    assert str(caught[0].message) == f"graspxfer.{name} is deprecated: use {home}.{name}"
    assert caught[0].filename == __file__  # it points at the caller's line
    assert name not in dir(graspxfer) and name not in graspxfer.__all__


@pytest.mark.parametrize("name", sorted(RENAMED))
def test_a_renamed_top_level_name_still_works_naming_its_new_name(name):
    home, new = RENAMED[name]
    with pytest.warns(DeprecationWarning) as caught:
        obj = getattr(graspxfer, name)
    assert obj is getattr(importlib.import_module(f"graspxfer.{home}"), new)
    assert str(caught[0].message) == f"graspxfer.{name} is deprecated: use graspxfer.{home}.{new}"
    # and from the old module, graspxfer.refinement (whose import warns once)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import graspxfer.refinement as old

    with pytest.warns(DeprecationWarning, match=f"graspxfer.orientation_search.{new}"):
        assert getattr(old, name) is obj
    assert old.__all__ == []


def test_the_old_module_name_of_the_orientation_search_still_resolves():
    # its first import warns (a fresh interpreter: this one may have imported it already)
    for code in ("import graspxfer.refinement", "import graspxfer; graspxfer.refinement"):
        run = subprocess.run(
            [sys.executable, "-W", "error::DeprecationWarning", "-c", code], capture_output=True, text=True
        )
        assert run.returncode != 0 and "use graspxfer.orientation_search" in run.stderr, (code, run.stderr)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        mod = graspxfer.refinement
    with pytest.warns(DeprecationWarning, match="use graspxfer.orientation_search.OrientationSearchOptions"):
        assert mod.RefinementOptions is graspxfer.orientation_search.OrientationSearchOptions
    c = graspxfer.PlannerConfig()
    with pytest.warns(DeprecationWarning, match=r"PlannerConfig.refinement is deprecated: use .orientation_search"):
        assert c.refinement.num_rotations == c.orientation_search.num_rotations
    with pytest.warns(DeprecationWarning):
        c2 = graspxfer.PlannerConfig(refinement=graspxfer.orientation_search.OrientationSearchOptions(num_rotations=7))
    assert c2.orientation_search.num_rotations == 7


def test_an_old_name_imports_from_the_top_level_with_the_warning():
    with pytest.warns(DeprecationWarning, match=r"graspxfer\.recognize is deprecated: use graspxfer\.recognition"):
        from graspxfer import recognize
    assert recognize is graspxfer.recognition.recognize


def test_the_alias_table_follows_the_submodules():
    # built from the submodules' __all__; it holds every old name, each at its home
    table = graspxfer._MOVED
    assert {n: table.get(n) for n in MOVED} == {n: f"graspxfer.{h}" for n, h in MOVED.items()}
    # and nothing else: a name bound since 0.2.0 was never top level (__init__._BOUND_AFTER_0_2)
    assert set(table) == set(MOVED)
    for name, home in table.items():
        assert name in importlib.import_module(home).__all__ and name not in CURATED


def test_an_unknown_name_is_still_an_attribute_error():
    with pytest.raises(AttributeError, match="no_such_name"):
        graspxfer.no_such_name  # noqa: B018
    # names that never were top level do not become aliases: cpd's own, Python-level helpers
    for name in ("rigid", "Result", "segment", "read_cloud", "config_yaml", "ArmModel", "IkMethod"):
        assert not hasattr(graspxfer, name), name
