"""Gripper collision from Python: known geometry, the table plane, batches, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import graspxfer
from graspxfer import collision
from shapes import grasp_frame, standing_box


@pytest.fixture(scope="module")
def scene() -> collision.CollisionScene:
    return graspxfer.collision.CollisionScene(
        standing_box(), graspxfer.GripperModel(), graspxfer.collision.CollisionSceneOptions(table_plane=[0, 0, 1, 0])
    )


def test_straddle_palm_and_fingers(scene):
    above = grasp_frame([0, 0, -1], [0, 0, 0.09])
    free = scene.check(above, 0.04, compute_distance=True)
    assert not free.collides and not free and free.hits == []
    assert 0.002 - 1e-9 <= free.min_distance <= 0.005 + 1e-9
    assert free.nearest.obstacle == collision.Obstacle.Object
    palm = scene.check(grasp_frame([0, 0, -1], [0, 0, 0.05]), 0.04)
    assert [(h.part, h.obstacle) for h in palm.hits] == [(collision.GripperPart.Palm, collision.Obstacle.Object)]
    tight = scene.check(above, 0.02)
    assert {h.part for h in tight.hits} == {collision.GripperPart.FingerNegative, collision.GripperPart.FingerPositive}
    assert scene.collides(above, 0.02) and not scene.collides(above, 0.04)


def test_table_plane(scene):
    low = scene.check(grasp_frame([1, 0, 0], [0, 0, 0.005]), 0.04)
    assert {h.obstacle for h in low.hits} == {collision.Obstacle.Table}
    assert len(low.hits) == 3
    table_only = collision.CollisionScene(
        np.zeros((0, 3)), options=collision.CollisionSceneOptions(table_plane=[0, 0, 1, 0])
    )
    r = table_only.check(grasp_frame([1, 0, 0], [0, 0, 0.05]), 0.04, compute_distance=True)
    assert r.min_distance == pytest.approx(0.02, abs=1e-12)
    assert r.nearest.part == collision.GripperPart.Palm


def test_gripper_model_is_configurable():
    g = collision.GripperModel(max_opening=0.08, clearance=0.0, finger_length=0.04)
    boxes = g.boxes(0.03)
    assert [b.part for b in boxes] == [
        collision.GripperPart.Palm,
        collision.GripperPart.FingerNegative,
        collision.GripperPart.FingerPositive,
    ]
    inner = boxes[2].T_grasp_box[1, 3] - boxes[2].size[1] / 2
    assert inner == pytest.approx(0.015)
    assert g.opening(0.2) == 0.08
    with pytest.raises(ValueError, match="finger_width"):
        collision.GripperModel(finger_width=0.0)


def test_batch_matches_single(scene):
    poses = np.stack([grasp_frame([0, 0, -1], [0.004 * (i % 7 - 3), 0, 0.03 + 0.002 * i]) for i in range(40)])
    widths = [0.02 + 0.001 * (i % 30) for i in range(40)]
    batch = scene.check(poses, widths)
    assert [r.collides for r in batch] == [scene.collides(T, w) for T, w in zip(poses, widths)]
    assert 0 < sum(r.collides for r in batch) < 40
    with pytest.raises(ValueError, match="widths"):
        scene.check(poses, widths[:3])
    with pytest.raises(ValueError, match="T_object_grasp"):
        scene.check(2 * np.eye(4), 0.04)
    with pytest.raises(ValueError, match="object_cloud"):
        collision.CollisionScene(np.zeros((5, 2)))
