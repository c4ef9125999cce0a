"""Grasp transfer from Python: exact under rigid and scaled warps, proper rotations otherwise."""

from __future__ import annotations

import numpy as np
import pytest

import graspxfer


def rot(axis, angle: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def grasps():
    out = []
    for k in range(4):
        T = np.eye(4)
        T[:3, :3] = rot([1, k, 2], 0.7 * k + 0.2)
        T[:3, 3] = [0.01 * k, -0.02, 0.03 * k]
        out.append(graspxfer.Grasp(f"g{k}", T, 0.02 + 0.01 * k, [f"tag{k}"]))
    return out


def test_scaled_rigid_warp_is_exact():
    R, t, s = rot([0.3, -1, 0.2], 2.1), np.array([0.3, 0.1, -0.4]), 1.25
    moved = graspxfer.transfer.transfer_grasps(grasps(), graspxfer.cpd.RigidWarp(s, R, t))
    for k, (g, m) in enumerate(zip(grasps(), moved)):
        assert (m.source_index, m.source_name, m.grasp.name, m.grasp.tags) == (k, g.name, g.name, g.tags)
        np.testing.assert_allclose(m.grasp.position, s * R @ g.position + t, atol=1e-15)
        np.testing.assert_allclose(m.grasp.rotation, R @ g.rotation, atol=1e-14)
        assert m.grasp.width == pytest.approx(s * g.width, abs=1e-15)
        assert m.distortion == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(m.pose, m.grasp.pose)


def test_affine_warps_give_proper_rotations_and_report_distortion():
    for B, reflected, distortion in [(np.diag([1.0, 1.0, -1.0]), True, 1.0), (np.diag([3.0, 1.0, 1.0]), False, 3.0)]:
        for m in graspxfer.transfer.transfer_grasps(grasps(), graspxfer.cpd.AffineWarp(B, np.zeros(3))):
            Rm = m.grasp.rotation
            np.testing.assert_allclose(Rm.T @ Rm, np.eye(3), atol=1e-12)
            assert np.linalg.det(Rm) == pytest.approx(1.0, abs=1e-12)
            assert m.reflected == reflected
            assert m.distortion == pytest.approx(distortion, rel=1e-12)
            # the width follows the stretch along the closing axis
            assert m.width_scale == pytest.approx(
                np.linalg.norm(B @ grasps()[m.source_index].rotation[:, 1]), rel=1e-12
            )


def test_through_a_cpd_warp_matches_its_transform_and_jacobian():
    rng = np.random.default_rng(0)
    X = rng.uniform(-0.05, 0.05, (150, 3))
    Y = X + 0.2 * X[:, [2, 0, 1]] ** 2
    res = graspxfer.cpd.nonrigid(X, Y, max_iterations=20)
    gs = grasps()
    moved = graspxfer.transfer.transfer_grasps(gs, res.warp)
    centres = np.array([g.position for g in gs])
    np.testing.assert_allclose([m.grasp.position for m in moved], res.transform(centres), atol=1e-15)
    np.testing.assert_allclose([m.jacobian for m in moved], res.jacobian(centres), atol=1e-15)


def test_bad_input():
    with pytest.raises(ValueError, match="warp: is null"):
        graspxfer.transfer.transfer_grasps(grasps(), None)
    bad = grasps()
    with pytest.raises(ValueError, match="width"):
        bad[2].width = -1.0
