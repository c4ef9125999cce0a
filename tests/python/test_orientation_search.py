"""Orientation search from Python: a callable IK (arrays or None), collisions, reasons, errors."""

from __future__ import annotations

import numpy as np
import pytest

import graspxfer
from graspxfer import orientation_search
from shapes import grasp_frame, standing_box


def grasp(approach, centre, width, name=""):
    return graspxfer.Grasp(grasp_frame(approach, centre), width, name=name)


def downward_ik(cone_deg, log=None):
    """Reachable when the TCP's z points within cone_deg of straight down; returns a list (not an array)."""

    def ik(T):
        if log is not None:
            log.append(np.array(T))
        z = T[:3, 2]
        if np.degrees(np.arccos(np.clip(-z[2], -1, 1))) > cone_deg:
            return None
        return list(z)

    return ik


T_BASE_OBJECT = np.array([[1.0, 0, 0, 0.5], [0, 1, 0, 0.1], [0, 0, 1, 0], [0, 0, 0, 1]])


def test_reachable_rotation_replaces_the_unreachable_original():
    log = []
    g = grasp([1, 0, 0], [0, 0, 0.05], 0.04, "side")
    res = graspxfer.orientation_search.search_orientations([g], [0.5], T_BASE_OBJECT, downward_ik(35, log))
    assert res.ok and res.status == orientation_search.OrientationSearchStatus.Ok
    assert res.angle == pytest.approx(np.pi / 3)
    assert res.deviation == pytest.approx(1 - np.cos(np.pi / 6))
    np.testing.assert_allclose(res.joints, res.T_base_tcp[:3, 2], atol=1e-12)
    np.testing.assert_allclose(res.T_base_grasp, T_BASE_OBJECT @ res.grasp.pose, atol=1e-12)
    assert len(log) == res.ik_calls == 12
    np.testing.assert_allclose(log[-1], res.T_base_tcp, atol=1e-12)
    assert res.grasp.name == "side"
    samples = res.candidates[0].samples
    assert [s.evaluated for s in samples].count(True) == 12
    assert samples[0].deviation == 0.0 and samples[0].cost >= 10.0


def test_colliding_candidate_skipped_then_reasons_when_none_feasible():
    scene = graspxfer.collision.CollisionScene(standing_box())
    inside = grasp([0, 0, -1], [0, 0, 0.05], 0.02, "inside")
    top = grasp([0, 0, -1], [0, 0, 0.09], 0.04, "top")
    res = graspxfer.orientation_search.search_orientations(
        [top, inside], [0.4, 0.9], T_BASE_OBJECT, downward_ik(30), scene=scene
    )
    assert res.ok and res.candidate == 0 and res.angle == 0.0
    assert res.candidates[0].index == 1 and res.candidates[0].collisions == 72
    assert "72 in collision" in res.candidates[0].reason

    # GraspQuality inputs: rejected ones are skipped with their reason; an IK that never succeeds.
    p = standing_box()
    n = np.zeros_like(p)
    n[np.isclose(np.abs(p[:, 1]), 0.02), 1] = 1.0
    n[np.all(n == 0, axis=1), 2] = 1.0
    q = graspxfer.quality.evaluate_grasps(p, n, [top, inside], graspxfer.quality.QualityOptions(max_opening=0.03))
    assert [x.status for x in q] == [graspxfer.quality.QualityStatus.TooWide, graspxfer.quality.QualityStatus.NoContact]
    res = graspxfer.orientation_search.search_orientations([top, inside], q, T_BASE_OBJECT, lambda T: None, scene=scene)
    assert res.status == orientation_search.OrientationSearchStatus.NoCandidates
    assert all(c.skipped for c in res.candidates)
    assert "too_wide" in res.candidates[0].reason
    res = graspxfer.orientation_search.search_orientations(
        [top, inside], [0.2, 0.1], T_BASE_OBJECT, lambda T: None, scene=scene
    )
    assert res.status == orientation_search.OrientationSearchStatus.NoneFeasible and not res.ok
    assert [c.collisions + c.ik_failures for c in res.candidates] == [72, 72]
    assert "unreachable" in res.candidates[0].reason
    assert res.candidate == -1


def test_backoff_clears_the_table_under_a_flat_part():
    # A 6 mm bar on the table z = 0, grasped from above with the centre 3.5 mm up: the 10 mm
    # fingertips are drawn back 7 mm (1 mm steps) to clear the table.
    x = np.arange(-0.05, 0.0501, 0.002)
    top = np.array([[a, b, 0.006] for a in x for b in np.arange(-0.01, 0.0101, 0.002)])
    sides = np.array([[a, b, c] for a in x for b in (-0.01, 0.01) for c in (0.0, 0.002, 0.004)])
    opts = graspxfer.collision.CollisionSceneOptions()
    opts.table_plane = np.array([0.0, 0, 1, 0])
    scene = graspxfer.collision.CollisionScene(np.vstack([top, sides]), graspxfer.GripperModel(), opts)
    g = grasp([0, 0, -1], [0, 0, 0.0035], 0.03)
    o = orientation_search.OrientationSearchOptions()
    assert (o.backoff_step, o.min_tip_reach) == (0.001, 0.0)
    res = graspxfer.orientation_search.search_orientations([g], [0.5], T_BASE_OBJECT, downward_ik(30), scene)
    assert res.ok and res.angle == 0.0
    assert res.backoff == pytest.approx(0.007, abs=1e-12)
    assert res.grasp.pose[2, 3] == pytest.approx(0.0105, abs=1e-12)
    assert res.candidates[0].backed_off == 1 and res.candidates[0].samples[0].backoff == res.backoff
    none = graspxfer.orientation_search.search_orientations(
        [g], [0.5], T_BASE_OBJECT, downward_ik(30), scene, orientation_search.OrientationSearchOptions(backoff_step=0.0)
    )
    assert not none.ok and none.candidates[0].collisions == 72
    with pytest.raises(ValueError, match="backoff_step"):
        graspxfer.orientation_search.search_orientations(
            [g],
            [0.5],
            T_BASE_OBJECT,
            downward_ik(30),
            scene,
            orientation_search.OrientationSearchOptions(backoff_step=-1.0),
        )


def test_options_and_samples():
    g = grasp([0, 0, -1], [0, 0, 0.09], 0.04)
    o = orientation_search.OrientationSearchOptions(num_rotations=12, include_flipped=False, exhaustive=True)
    assert len(orientation_search.orientation_samples(g, o)) == 12
    res = graspxfer.orientation_search.search_orientations([g], [1.0], np.eye(4), downward_ik(45), options=o)
    assert res.ok and res.candidates[0].samples_evaluated == 12
    assert 12 - res.candidates[0].ik_failures == 3  # 0 and +-30 deg
    flip = np.eye(4)
    flip[:3, :3] = np.diag([1.0, -1.0, -1.0])
    o.T_grasp_tcp = flip
    res = graspxfer.orientation_search.search_orientations([g], [1.0], np.eye(4), downward_ik(1), options=o)
    assert res.ok and abs(res.angle) == pytest.approx(np.pi)


def test_errors():
    g = grasp([0, 0, -1], [0, 0, 0.09], 0.04)
    with pytest.raises(ValueError, match="ik"):
        graspxfer.orientation_search.search_orientations([g], [1.0], np.eye(4), "not callable")
    with pytest.raises(ValueError, match="ik"):
        graspxfer.orientation_search.search_orientations([g], [1.0], np.eye(4), lambda T: "joints")
    with pytest.raises(ValueError, match="qualities"):
        graspxfer.orientation_search.search_orientations([g], [1.0, 2.0], np.eye(4), lambda T: None)
    with pytest.raises(ValueError, match="infeasible_cost"):
        graspxfer.orientation_search.search_orientations(
            [g],
            [1.0],
            np.eye(4),
            lambda T: None,
            options=orientation_search.OrientationSearchOptions(infeasible_cost=0.5),
        )

    def boom(T):
        raise KeyError("robot offline")

    with pytest.raises(KeyError, match="robot offline"):
        graspxfer.orientation_search.search_orientations([g], [1.0], np.eye(4), boom)
