"""One field list per options struct, one name table per enum (issue 18, move 2): the bindings'
attributes, keyword constructors, config keys and enum spellings all come from the field lists
(cpp/src/<layer>/fields.hpp) and the name tables (cpp/src/<layer>/enum_names.hpp)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import graspxfer
from graspxfer import perception
from graspxfer.kinematics import IkMethod, IkOptions, IkStatus

OPTIONS = [
    graspxfer.recognition.AlignOptions,
    graspxfer.recognition.RecognitionOptions,
    graspxfer.quality.QualityOptions,
    graspxfer.orientation_search.OrientationSearchOptions,
    graspxfer.GripperModel,
    graspxfer.collision.CollisionSceneOptions,
    graspxfer.completion.CompletionOptions,
    graspxfer.completion.PoseRefinementOptions,
    graspxfer.completion.VisibilityOptions,
    graspxfer.PlannerConfig,
    IkOptions,
    perception.SegmentationConfig,
    perception.OrientedBox,
    perception.PlaneOptions,
    perception.DbscanOptions,
]


@pytest.mark.parametrize("cls", OPTIONS, ids=lambda c: c.__name__)
def test_every_listed_field_is_an_attribute_and_a_keyword(cls):
    keys = cls._field_keys
    assert keys, cls
    default = cls()
    for attr in keys:
        value = getattr(default, attr)
        made = cls(**{attr: value})  # the keyword constructor takes every field
        a, b = getattr(made, attr), value
        if isinstance(b, np.ndarray):
            np.testing.assert_array_equal(a, b)
        elif not hasattr(b, "_field_keys"):
            assert a == b, (cls.__name__, attr)
        assert getattr(cls, attr).__doc__, f"{cls.__name__}.{attr} has no docstring"
    with pytest.raises(ValueError, match="unknown option 'no_such_field'"):
        cls(no_such_field=1)
    with pytest.raises(TypeError):  # also a TypeError, as a Python signature would raise
        cls(no_such_field=1)


def test_config_keys_are_the_listed_fields():
    tree = json.loads(graspxfer.PlannerConfig().to_json())
    keys = graspxfer.PlannerConfig._field_keys
    assert set(tree) == set(keys.values())  # every PlannerConfig field is in the file
    align = tree["recognition"]["align"]
    assert "lambda" in align and "lam" not in align and "num_threads" not in align
    assert set(align) | {"num_threads"} == set(graspxfer.recognition.AlignOptions._field_keys.values())


def test_lam_is_the_python_name_and_lambda_a_deprecated_alias():
    o = graspxfer.recognition.AlignOptions(lam=7.0)
    assert o.lam == 7.0
    with pytest.warns(DeprecationWarning, match="use .lam"):
        assert getattr(o, "lambda") == 7.0
    with pytest.warns(DeprecationWarning):
        setattr(o, "lambda", 3.0)
    assert o.lam == 3.0
    c = graspxfer.PlannerConfig()
    c.recognition.align.lam = 12.5
    assert json.loads(c.to_json())["recognition"]["align"]["lambda"] == 12.5
    back = graspxfer.PlannerConfig.from_json(c.to_json())
    assert back.recognition.align.lam == 12.5


def test_enum_members_are_pascal_case_and_old_names_still_work():
    assert IkMethod.KdlNr.name == "KdlNr" and IkStatus.NotConverged.name == "NotConverged"
    assert graspxfer.quality.QualityStatus.OutsideFrictionCone.name == "OutsideFrictionCone"
    assert perception.ClusterMethod.Lccp.name == "Lccp"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert graspxfer.recognition.Criterion.deformation == graspxfer.recognition.Criterion.Deformation
        assert graspxfer.recognition.Criterion.nonrigid == graspxfer.recognition.Criterion.Nonrigid
    assert graspxfer.recognition.Criterion.Rigid.name == "Rigid"
    c = graspxfer.PlannerConfig()
    c.ik.method = IkMethod.KdlNr
    c.recognition.criterion = graspxfer.recognition.Criterion.Rigid
    tree = json.loads(c.to_json())
    assert tree["ik"]["method"] == "kdl_nr" and tree["recognition"]["criterion"] == "rigid"


def test_plan_status_and_rank_by_are_str_enums():
    S, R = graspxfer.PlanStatus, graspxfer.planner.RankBy
    assert S.NoObject == "no_object" and isinstance(S.Ok, str) and f"{S.TooFewPoints}" == "too_few_points"
    assert json.dumps({"s": S.Ok}) == '{"s": "ok"}' and {"ok": 1}[S.Ok] == 1
    assert [m.value for m in R] == ["isotropy", "epsilon", "antipodal"]
    c = graspxfer.PlannerConfig()
    assert c.rank_by is R.Antipodal and c.rank_by == "antipodal"
    c.rank_by = R.Epsilon
    assert c.rank_by == "epsilon"
    c.rank_by = "isotropy"
    assert c.rank_by is R.Isotropy
    with pytest.raises(ValueError, match="rank_by: expected 'isotropy', 'epsilon' or 'antipodal', got 'best'"):
        c.rank_by = "best"


def test_plane_and_dbscan_options_match_the_positional_calls():
    rng = np.random.default_rng(0)
    table = np.c_[rng.uniform(-0.3, 0.3, (2000, 2)), rng.normal(0.0, 0.001, 2000)]
    blob = rng.normal([0.0, 0.0, 0.05], 0.01, (300, 3))
    pts = np.vstack([table, blob])
    a = perception.remove_plane(pts, 0.01, 4.0, 500, 0.1, True, [0, 0, 1], [0, 0, 1], 0.2)
    b = perception.remove_plane(
        pts, perception.PlaneOptions(distance=0.01, max_iterations=500, viewpoint=[0, 0, 1], axis=[0, 0, 1], angle=0.2)
    )
    assert a.found and list(a.kept) == list(b.kept) and np.allclose(a.coefficients, b.coefficients)
    c = perception.dbscan(blob, 0.01, 6)
    d = perception.dbscan(blob, options=perception.DbscanOptions(eps=0.01, min_points=6))
    assert list(c.labels) == list(d.labels) and c.num_clusters == d.num_clusters
    assert perception.DbscanOptions().min_points == perception.SegmentationConfig().cluster_min_points


def test_every_status_is_a_str_enum_equal_to_its_value():
    import pickle

    from graspxfer import PlanStatus
    from graspxfer.orientation_search import OrientationSearchStatus
    from graspxfer.perception import SegmentationStatus
    from graspxfer.quality import QualityStatus

    for enum in (PlanStatus, QualityStatus, OrientationSearchStatus, SegmentationStatus, IkStatus):
        for member in enum:
            assert isinstance(member, str) and member == member.value and f"{member}" == member.value
            assert enum(member.value) is member and pickle.loads(pickle.dumps(member)) is member
            assert json.dumps(member) == f'"{member.value}"'
    assert QualityStatus.TooWide == "too_wide" and IkStatus.NotConverged == "not_converged"
    # A result's status is the enum's member, so it compares with a plain str.
    res = perception.segment(np.zeros((0, 3)))
    assert res.status == "no_points" and res.status is SegmentationStatus.NoPoints
