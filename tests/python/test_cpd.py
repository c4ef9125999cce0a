"""CPD from Python: known transforms, the pycpd oracle, Jacobians, determinism, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import graspxfer
from graspxfer import cpd
from shapes import mug, rot


def bend(p: np.ndarray) -> np.ndarray:
    q = p.copy()
    q[:, 0] += 2.0 * p[:, 2] ** 2
    q[:, 1] += 0.01 * np.sin(20 * p[:, 2])
    return q


def normalise(p: np.ndarray) -> np.ndarray:
    c = p - p.mean(axis=0)
    return c / np.sqrt((c**2).sum(axis=1).mean())


def test_rigid_recovers_similarity():
    X = mug(400, 1)
    R, s, t = rot(0.4, -0.3, 1.2), 0.8, np.array([0.2, -0.1, 0.05])
    Y = s * X @ R.T + t
    res = cpd.rigid(X, Y, tol=1e-12, max_iterations=500, precision="double")
    assert res.scale == pytest.approx(s, abs=1e-9)
    np.testing.assert_allclose(res.rotation, R, atol=1e-9)
    np.testing.assert_allclose(res.translation, t, atol=1e-9)
    np.testing.assert_allclose(res.matrix[:3, :3], s * R, atol=1e-9)
    np.testing.assert_allclose(res.transform(X), Y, atol=1e-9)
    J = res.jacobian(X[:5])
    assert J.shape == (5, 3, 3)
    np.testing.assert_allclose(J[2], s * R, atol=1e-9)


def test_affine_recovers_known_affine():
    X = mug(400, 2)
    B = np.array([[1.2, 0.1, 0.0], [-0.05, 0.9, 0.1], [0.02, 0.0, 1.1]])
    t = np.array([0.02, 0.03, -0.01])
    res = cpd.affine(X, X @ B.T + t, tol=1e-12, max_iterations=1000, precision="double")
    np.testing.assert_allclose(res.B, B, atol=1e-7)
    np.testing.assert_allclose(res.translation, t, atol=1e-8)


@pytest.mark.parametrize("w", [0.0, 0.1])
def test_nonrigid_reproduces_pycpd(w):
    pycpd = pytest.importorskip("pycpd", reason="pycpd (the reference CPD, in the [test] extra) not installed")
    X = normalise(mug(250, 3))
    Y = normalise(bend(mug(280, 4)))
    ref = pycpd.DeformableRegistration(X=Y, Y=X, alpha=50.0, beta=2.0, w=w, tolerance=1e-3, max_iterations=100)
    ty, _ = ref.register()
    res = cpd.nonrigid(
        X,
        Y,
        beta=2.0,
        lam=50.0,
        w=w,
        normalize=False,
        low_rank=False,
        estep="exact",
        precision="double",
        stop="sigma2",
        tol=1e-3,
        max_iterations=100,
    )
    assert res.iterations == ref.iteration
    scale = np.abs(ty).max()
    assert np.abs(res.warped - ty).max() <= 1e-6 * scale
    assert res.sigma2 == pytest.approx(ref.sigma2, rel=1e-6)


def test_nonrigid_jacobian_matches_finite_differences():
    X, Y = mug(400, 5), bend(mug(450, 6))
    res = cpd.nonrigid(X, Y, w=0.05)
    z = np.array([[0.0, 0.0, 0.05], [0.04, 0.0, 0.02], [0.07, 0.0, 0.05], [0.3, 0.2, -0.1]])
    J = res.jacobian(z)
    h = 1e-5
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd = (res.transform(z + e) - res.transform(z - e)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], fd, atol=1e-6)


def test_nonrigid_recovers_bend():
    X = mug(600, 7)
    Y = bend(mug(700, 8)) + np.random.default_rng(0).normal(0, 0.001, (700, 3))
    res = cpd.nonrigid(X, Y, w=0.1)
    err = np.linalg.norm(res.warped - bend(X), axis=1).mean()
    assert err < 0.005, err  # correspondence error; sliding along the surface included
    assert res.converged and 0 < res.rank < 600
    assert len(res.objective) == res.iterations
    assert res.seconds > 0


def test_deterministic_across_runs_and_threads():
    X, Y = mug(600, 9), bend(mug(650, 10))
    a = cpd.nonrigid(X, Y, w=0.1, num_threads=1)
    b = cpd.nonrigid(X, Y, w=0.1, num_threads=1)
    c = cpd.nonrigid(X, Y, w=0.1, num_threads=2)
    assert np.array_equal(a.warped, b.warped)
    assert np.abs(a.warped - c.warped).max() <= 1e-9


def test_single_and_double_precision_agree():
    X, Y = mug(600, 14), bend(mug(650, 15))
    single = cpd.nonrigid(X, Y, w=0.1, precision="single")
    double = cpd.nonrigid(X, Y, w=0.1, precision="double")
    default = cpd.nonrigid(X, Y, w=0.1)
    assert np.array_equal(default.warped, single.warped)  # single is the default
    assert single.iterations == double.iterations
    assert np.abs(single.warped - double.warped).max() <= 1e-8  # metres, on a 10 cm object
    assert cpd.kernel_isa() in ("avx512", "avx2", "generic")


def test_warp_composition():
    X = mug(300, 11)
    R = rot(0.1, 0.2, 0.3)
    rigid = graspxfer.cpd.RigidWarp(2.0, R, np.array([1.0, 0.0, 0.0]))
    affine = graspxfer.cpd.AffineWarp(np.diag([1.0, 2.0, 3.0]), np.zeros(3))
    both = graspxfer.cpd.compose(rigid, affine)
    np.testing.assert_allclose(both.transform(X), affine.transform(rigid.transform(X)), atol=1e-12)
    np.testing.assert_allclose(both.jacobian(X[:1])[0], np.diag([1.0, 2.0, 3.0]) @ (2.0 * R), atol=1e-12)
    assert both.kind == "composed" and len(both.stages) == 2


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(beta=0.0), "beta"),
        (dict(lam=-1.0), "lambda"),
        (dict(w=1.0), "w"),
        (dict(w=-0.5), "w"),
        (dict(estep="fast"), "estep"),
        (dict(stop="never"), "stop"),
        (dict(precision="half"), "precision"),
        (dict(max_iterations=0), "max_iterations"),
    ],
)
def test_bad_options_raise(kwargs, match):
    X = mug(50, 12)
    with pytest.raises(ValueError, match=match):
        cpd.nonrigid(X, X, **kwargs)


def test_bad_clouds_raise():
    X = mug(50, 13)
    bad = X.copy()
    bad[7, 2] = np.nan
    with pytest.raises(ValueError, match="source: point 7 is not finite"):
        cpd.nonrigid(bad, X)
    with pytest.raises(ValueError, match="target"):
        cpd.rigid(X, np.full((10, 3), np.inf))
    with pytest.raises(ValueError, match=r"target: expected shape \(N, 3\), got \(10, 2\)"):
        cpd.rigid(X, np.zeros((10, 2)))
    with pytest.raises(ValueError, match="at least"):
        cpd.rigid(X[:2], X)
    with pytest.raises(ValueError, match="identical"):
        cpd.nonrigid(np.ones((20, 3)), X)
    with pytest.raises(ValueError, match="source"):
        cpd.affine("not a cloud", X)
    # Non-contiguous and integer inputs are accepted (converted once).
    res = cpd.rigid(np.asfortranarray(X), np.round(X * 1e6).astype(np.int64) / 1e6)
    assert res.scale == pytest.approx(1.0, abs=1e-3)


def test_options_objects_and_keyword_overrides_are_the_same_registration():
    X = mug(150, 21)
    Y = 0.9 * X @ rot(0.2, 0.1, -0.3).T + 0.01
    opts = cpd.RigidOptions(w=0.1, scale=False, max_iterations=40, stop="sigma2")
    a = cpd.rigid(X, Y, opts)
    b = cpd.rigid(X, Y, w=0.1, scale=False, max_iterations=40, stop="sigma2")
    c = cpd.rigid(X, Y, cpd.RigidOptions(w=0.1), scale=False, max_iterations=40, stop=cpd.Stop.Sigma2)
    np.testing.assert_array_equal(a.warped, b.warped)
    np.testing.assert_array_equal(a.warped, c.warped)
    assert a.scale == 1.0 and a.iterations <= 40
    # The overrides act on a copy: the options object is unchanged.
    cpd.rigid(X, Y, opts, w=0.3)
    assert opts.w == 0.1 and opts.stop == "sigma2"
    n1 = cpd.nonrigid(X, Y, cpd.NonrigidOptions(beta=3.0, lam=10.0, max_iterations=15))
    n2 = cpd.nonrigid(X, Y, beta=3.0, lam=10.0, max_iterations=15)
    np.testing.assert_array_equal(n1.warped, n2.warped)
    assert cpd.NonrigidOptions().lam == 50.0 and cpd.NonrigidOptions().beta == 2.0
    e1 = cpd.affine(X, Y, cpd.AffineOptions(precision="double", max_iterations=20))
    e2 = cpd.affine(X, Y, precision="double", max_iterations=20)
    np.testing.assert_array_equal(e1.warped, e2.warped)


def test_unknown_overrides_and_wrong_options_are_named():
    X = mug(50, 22)
    with pytest.raises(graspxfer.UnknownOptionError, match="rigid: unknown option 'sclae'"):
        cpd.rigid(X, X, sclae=False)
    with pytest.raises(graspxfer.UnknownOptionError, match="nonrigid: unknown option 'lambda_'"):
        cpd.nonrigid(X, X, lambda_=3.0)
    with pytest.raises(TypeError, match="rigid: options must be a RigidOptions or None"):
        cpd.rigid(X, X, True)
    with pytest.raises(TypeError, match="nonrigid: options must be a NonrigidOptions or None"):
        cpd.nonrigid(X, X, cpd.RigidOptions())
    with pytest.raises(ValueError, match="stop: expected 'objective' or 'sigma2', got 'bogus'"):
        cpd.rigid(X, X, stop="bogus")
