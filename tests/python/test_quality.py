"""Grasp quality from Python: closed forms, the scipy/qhull oracle for epsilon, statuses, batches, bad input."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import quality
from shapes import top_down

ACRONYM = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real" / "grasps" / "acronym_mug"


def box(A: float, B: float, C: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Surface of [-A, A] x [-B, B] x [-C, C] on a grid of spacing h, with outward normals."""
    half = np.array([A, B, C])
    pts, nrm = [], []
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        gu = np.arange(-round(half[u] / h), round(half[u] / h) + 1) * h
        gv = np.arange(-round(half[v] / h), round(half[v] / h) + 1) * h
        U, V = np.meshgrid(gu, gv, indexing="ij")
        for sign in (-1.0, 1.0):
            p = np.zeros((U.size, 3))
            p[:, axis], p[:, u], p[:, v] = sign * half[axis], U.ravel(), V.ravel()
            n = np.zeros_like(p)
            n[:, axis] = sign
            pts.append(p)
            nrm.append(n)
    p, n = np.vstack(pts), np.vstack(nrm)
    _, idx = np.unique(np.round(p / h).astype(int), axis=0, return_index=True)  # edges once
    return p[idx], n[idx]


def test_box_isotropy_closed_form_and_grasp_type():
    p, n = box(0.03, 0.02, 0.05, 0.0025)
    L = np.sqrt(((p - p.mean(0)) ** 2).sum(1).mean())
    g = graspxfer.Grasp(top_down(), 0.06, name="centre", tags=["test"])
    assert g.width == 0.06 and g.name == "centre" and g.tags == ["test"]
    np.testing.assert_allclose(g.pose, top_down())
    q = graspxfer.quality.evaluate_grasp(p, n, g)
    assert q.ok and q.status == graspxfer.quality.QualityStatus.Ok and q.reason == ""
    assert q.width == pytest.approx(0.04, abs=1e-12)
    np.testing.assert_allclose(q.contacts, [[0, -0.02, 0], [0, 0.02, 0]], atol=1e-12)
    assert q.isotropy == pytest.approx(min(0.02 / L, L / 0.02), abs=1e-12)
    q = graspxfer.quality.evaluate_grasp(p, n, g, quality.QualityOptions(characteristic_length=0.04))
    assert q.isotropy == pytest.approx(0.5, abs=1e-12)


def test_epsilon_matches_scipy_convex_hull():
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(20):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        mid = 0.01 * rng.normal(size=3)
        c = np.array([mid - 0.03 * axis, mid + 0.03 * axis])
        n = np.array([axis + 0.25 * rng.normal(size=3), -axis + 0.25 * rng.normal(size=3)])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        ref, L = 0.005 * rng.normal(size=3), 0.05
        W = quality.primitive_wrenches(c, n, ref, L, 0.5, 0.005, 8)
        assert W.shape == (32, 6)
        hull = ConvexHull(W)
        offsets = -hull.equations[:, -1]  # normal . x + offset <= 0 inside, |normal| = 1
        expected = offsets.min() if offsets.min() > 0 else 0.0
        eps = quality.ferrari_canny_l1(c, n, ref, L, 0.5, 0.005, 8)
        assert eps == pytest.approx(expected, abs=1e-9)
        checked += expected > 0
    assert checked >= 10


def test_statuses_and_metrics_of_rejected_grasps():
    p, n = box(0.03, 0.02, 0.05, 0.0025)
    ev = quality.GraspEvaluator(p, n, quality.QualityOptions(max_opening=0.035))
    assert len(ev) == len(p)
    assert ev.options.max_opening == 0.035
    wide = ev.evaluate(graspxfer.Grasp(top_down(), 0.06))
    assert wide.status == quality.QualityStatus.TooWide
    assert (wide.isotropy, wide.epsilon, wide.antipodal_score) == (-1.0, -1.0, -1.0)
    assert "maximum opening" in wide.reason
    miss = ev.evaluate(graspxfer.Grasp(top_down((0.06, 0, 0)), 0.06))
    assert miss.status == quality.QualityStatus.NoContact
    assert list(miss.points_near_axis) == [0, 0]
    T = top_down()
    a = np.radians(30)
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    T[:3, :3] = Rz @ T[:3, :3]
    oblique = quality.evaluate_grasp(p, n, graspxfer.Grasp(T, 0.07), quality.QualityOptions(axis_tolerance=0.005))
    assert oblique.status == quality.QualityStatus.OutsideFrictionCone
    np.testing.assert_allclose(oblique.cone_angles, [a, a], atol=1e-9)


def test_approach_tilt_is_ignored_unless_asked_and_jaws_meet_the_nearest_point():
    p, n = box(0.03, 0.02, 0.05, 0.0025)
    side = np.abs(n[:, 1]) > 0.5
    tilt = np.radians(40)
    n = n.copy()
    n[side] = np.c_[np.zeros(side.sum()), n[side, 1] * np.cos(tilt), np.full(side.sum(), np.sin(tilt))]
    g = graspxfer.Grasp(top_down(), 0.06)
    q = quality.evaluate_grasp(p, n, g)
    assert quality.QualityOptions().ignore_approach_tilt is True
    assert q.ok and q.antipodal_score == pytest.approx(1.0, abs=1e-7)
    full = quality.evaluate_grasp(p, n, g, quality.QualityOptions(ignore_approach_tilt=False))
    assert full.status == quality.QualityStatus.OutsideFrictionCone
    np.testing.assert_allclose(full.cone_angles, [tilt, tilt], atol=1e-9)
    # A grasp centred 15 mm off the box's middle (inside it): the -y jaw closes past the centre.
    off = quality.evaluate_grasp(p, n, graspxfer.Grasp(top_down((0, 0.03, 0)), 0.12))
    assert off.ok and off.width == pytest.approx(0.04, abs=1e-12)
    assert list(off.points_near_axis) == [off.points_near_axis[0], 0]


def test_batch_matches_single_and_releases_the_gil():
    p, n = box(0.03, 0.02, 0.05, 0.0025)
    rng = np.random.default_rng(1)
    grasps = []
    for _ in range(300):
        T = top_down((0.02 * rng.uniform(-1, 1), 0.0, 0.04 * rng.uniform(-1, 1)))
        grasps.append(graspxfer.Grasp(T, 0.07))
    ev = quality.GraspEvaluator(p, n, quality.QualityOptions(num_threads=2))
    batch = ev.evaluate(grasps)
    free = quality.evaluate_grasps(p, n, grasps)
    for g, b, f in zip(grasps[:50], batch, free):
        one = ev.evaluate(g)
        assert (
            (one.status, one.isotropy, one.epsilon)
            == (b.status, b.isotropy, b.epsilon)
            == (f.status, f.isotropy, f.epsilon)
        )
    # Another Python thread keeps running while the batch evaluates.
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(1)

    t = threading.Thread(target=tick)
    t.start()
    for _ in range(3):
        ev.evaluate(grasps)
    stop.set()
    t.join()
    assert len(ticks) > 0


def test_bad_input_raises_value_error():
    p, n = box(0.03, 0.02, 0.05, 0.005)
    g = graspxfer.Grasp(top_down(), 0.06)
    with pytest.raises(ValueError, match="normals"):
        quality.evaluate_grasp(p, n[:5], g)
    with pytest.raises(ValueError, match="cloud"):
        quality.evaluate_grasp(p[:, :2], n, g)
    with pytest.raises(ValueError, match="friction"):
        quality.evaluate_grasp(p, n, g, quality.QualityOptions(friction=-1))
    with pytest.raises(ValueError, match="width"):
        graspxfer.Grasp(top_down(), 0.0)
    with pytest.raises(ValueError, match="pose"):
        graspxfer.Grasp(np.ones((4, 4)), 0.05)
    with pytest.raises(ValueError, match="contacts"):
        quality.ferrari_canny_l1(np.zeros((3, 3)), np.zeros((2, 3)), np.zeros(3), 1.0, 0.5, 0.005, 8)


def test_acronym_mug_metrics_are_computed():
    h5py = pytest.importorskip("h5py", reason="h5py not installed")
    if not ACRONYM.is_dir():
        pytest.skip(f"shared data absent: {ACRONYM}")
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from eval_acronym_quality import T_ACRONYM_OURS, load_obj, roc_auc, sample_surface

    with h5py.File(sorted(ACRONYM.glob("*.h5"))[0], "r") as f:
        T = f["grasps/transforms"][()][:400]
        held = f["grasps/qualities/flex/object_in_gripper"][()][:400]
        scale = float(f["object/scale"][()])
    v, fc = load_obj(sorted(ACRONYM.glob("*.obj"))[0])
    cloud, normals = sample_surface(v * scale, fc, 3000, 0)
    res = quality.evaluate_grasps(
        cloud, normals, [graspxfer.Grasp(t @ T_ACRONYM_OURS, 0.08) for t in T], quality.QualityOptions(max_opening=0.08)
    )
    ok = np.array([r.ok for r in res])
    # ACRONYM's grasps were sampled as antipodal, collision-free Panda grasps: most pass.
    assert ok.mean() > 0.5
    w = np.array([r.width for r in res])
    assert np.all(w[ok] <= 0.08)
    auc = roc_auc(np.array([r.antipodal_score for r in res]), held)
    assert 0.0 <= auc <= 1.0
    assert roc_auc(np.array([1.0, 2.0, 3.0]), np.array([0, 0, 1])) == 1.0
    assert roc_auc(np.array([1.0, 1.0]), np.array([0, 1])) == 0.5
