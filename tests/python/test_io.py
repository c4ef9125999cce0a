"""graspxfer.io from Python: every format round trip, organised clouds with NaN, meshes, sampling,
malformed files, and the real data in ../shared (skipped when absent)."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import io
from shapes import CUBE_TRIANGLES

REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "real"
needs_real = pytest.mark.skipif(not REAL.is_dir(), reason=f"shared data not found at {REAL}")

FORMATS = [
    ("pcd", False, False),
    ("pcd", True, False),
    ("pcd", True, True),
    ("ply", False, False),
    ("ply", True, False),
]


@pytest.mark.parametrize("ext,binary,compressed", FORMATS)
def test_round_trip_organised_cloud(tmp_path, ext, binary, compressed):
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(12, 3))
    pts[[2, 7]] = np.nan
    normals = rng.normal(size=(12, 3))
    colors = rng.integers(0, 256, (12, 3)).astype(np.uint8)
    labels = np.arange(12, dtype=np.uint32) * 3 + 1
    data = io.CloudData(pts, normals=normals, colors=colors, labels=labels, width=4, height=3)
    path = tmp_path / f"cloud.{ext}"
    io.write_cloud_data(path, data, binary=binary, compressed=compressed)

    full = io.read_cloud_data(path, keep_invalid=True)
    assert (full.width, full.height, full.organized) == (4, 3, True)
    ok = ~np.isnan(pts).any(axis=1)
    assert np.isnan(full.points[~ok]).any(axis=1).all()
    tol = 2e-5 if (ext, binary) == ("ply", False) else 1e-6
    np.testing.assert_allclose(full.points[ok], pts[ok], atol=tol)
    np.testing.assert_allclose(full.normals[ok], normals[ok], atol=tol)
    np.testing.assert_array_equal(full.colors[ok], colors[ok])
    np.testing.assert_array_equal(full.labels[ok], labels[ok])
    assert full.labels.dtype == np.uint32 and full.colors.dtype == np.uint8

    valid = io.read_cloud_data(str(path))
    np.testing.assert_array_equal(valid.indices, np.flatnonzero(ok))
    np.testing.assert_allclose(valid.points, pts[valid.indices], atol=tol)
    assert io.read_cloud(path).shape == (10, 3)


def test_write_cloud_points_and_normals(tmp_path):
    pts = np.array([[0.0, 0.0, 1.0], [0.5, -0.25, 2.0], [1e-3, 2e-3, 3e-3]])
    normals = np.eye(3)
    for ext in ("pcd", "ply"):
        io.write_cloud(tmp_path / f"a.{ext}", pts)
        io.write_cloud(tmp_path / f"b.{ext}", pts.tolist(), normals=normals, binary=False)
        np.testing.assert_allclose(io.read_cloud(tmp_path / f"a.{ext}"), pts, atol=1e-7)
        b = io.read_cloud_data(tmp_path / f"b.{ext}")
        np.testing.assert_allclose(b.normals, normals, atol=1e-6)
        assert io.read_cloud_data(tmp_path / f"a.{ext}").normals.shape == (0, 3)
    with pytest.raises(ValueError, match="points"):
        io.write_cloud(tmp_path / "c.pcd", np.zeros((4, 2)))
    with pytest.raises(ValueError, match="normals"):
        io.write_cloud(tmp_path / "c.pcd", pts, normals=np.zeros((2, 3)))
    with pytest.raises(graspxfer.FileFormatError, match="unknown extension"):
        io.write_cloud(tmp_path / "c.txt", pts)


def test_file_errors_are_file_format_errors_and_oserrors_and_ioerror_is_a_deprecated_alias(tmp_path):
    assert issubclass(graspxfer.FileFormatError, graspxfer.Error)
    assert issubclass(graspxfer.FileFormatError, OSError)
    with pytest.raises(OSError, match="unknown extension"):
        io.write_cloud(tmp_path / "c.txt", np.zeros((4, 3)))
    assert "IOError" not in graspxfer.__all__ and "FileFormatError" in graspxfer.__all__
    names: dict = {}
    exec("from graspxfer import *", names)
    assert "IOError" not in names  # the builtin IOError is no longer shadowed
    with pytest.warns(DeprecationWarning, match="FileFormatError"):
        assert graspxfer.IOError is graspxfer.FileFormatError


def _expect_file_format_error(path: Path, what: str, mesh: bool = False, data: str | bytes | None = None):
    """Reading `path` (after writing `data` there, text or bytes, when given) raises a
    FileFormatError naming the path and `what`."""
    if isinstance(data, str):
        path.write_text(data)
    elif data is not None:
        path.write_bytes(data)
    with pytest.raises(graspxfer.FileFormatError) as e:
        io.read_mesh(path) if mesh else io.read_cloud(path)
    assert str(path) in str(e.value)
    assert what in str(e.value)


def test_malformed_files_raise_file_format_error(tmp_path):
    rng = np.random.default_rng(7)
    noise = rng.integers(0, 256, 4096, dtype=np.uint8).tobytes()
    for ext in ("pcd", "ply"):
        _expect_file_format_error(tmp_path / f"r.{ext}", "not a P", data=noise)
    _expect_file_format_error(tmp_path / "r.obj", "not a text OBJ", mesh=True, data=noise)
    _expect_file_format_error(tmp_path / "e.pcd", "empty file", data=b"")
    _expect_file_format_error(tmp_path / "missing.ply", "no such file")
    _expect_file_format_error(tmp_path / "c.xyz", "unknown extension", data="1 2 3\n")

    head = "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
    short = head + "WIDTH 4\nHEIGHT 1\nPOINTS 4\nDATA ascii\n1 2 3\n"
    _expect_file_format_error(tmp_path / "lie.pcd", "truncated ascii body", data=short)

    def written(name: str, **kwargs) -> bytes:
        """The bytes of 50 random points written to `name`."""
        io.write_cloud(tmp_path / name, rng.normal(size=(50, 3)), **kwargs)
        return (tmp_path / name).read_bytes()

    raw = written("good.pcd", binary=True)
    body = raw.index(b"DATA binary\n") + 12
    _expect_file_format_error(tmp_path / "cut.pcd", "truncated binary body", data=raw[: body + 100])
    lie = raw.replace(b"WIDTH 50", b"WIDTH 70").replace(b"POINTS 50", b"POINTS 70")
    # PCL pads files to a page: cut the padding
    _expect_file_format_error(tmp_path / "lie2.pcd", "header promises 70 points", data=lie[: body + 600])

    raw = written("good_c.pcd", compressed=True)
    body = raw.index(b"DATA binary_compressed\n") + 23
    _expect_file_format_error(tmp_path / "cut_c.pcd", "truncated binary_compressed body", data=raw[: body + 30])

    raw = written("good.ply")
    _expect_file_format_error(tmp_path / "cut.ply", "truncated binary body", data=raw[:-30])


def test_meshes_and_sampling(tmp_path):
    # A 1 x 1 square and a 2 x 2 square: the second should get 80% of the samples.
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [2, 0, 1], [2, 2, 1], [0, 2, 1]], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    mesh = io.Mesh(v, f)
    for name, binary in (("m.ply", True), ("m_ascii.ply", False), ("m.obj", True)):
        io.write_mesh(tmp_path / name, mesh, binary=binary)
        back = io.read_mesh(tmp_path / name, scale=0.5)
        np.testing.assert_array_equal(back.triangles, f)
        np.testing.assert_allclose(back.vertices, 0.5 * v, atol=1e-7)
    pts, normals = io.sample_surface(mesh, 20000, seed=4, return_normals=True)
    assert pts.shape == normals.shape == (20000, 3)
    top = np.isclose(pts[:, 2], 1.0)
    assert top.mean() == pytest.approx(0.8, abs=0.01)
    np.testing.assert_allclose(normals, np.tile([0.0, 0.0, 1.0], (20000, 1)), atol=1e-12)
    np.testing.assert_allclose(pts[top, :2].mean(axis=0), [1.0, 1.0], atol=0.02)
    np.testing.assert_array_equal(io.sample_surface(mesh, 100, seed=4), pts[:100])
    with pytest.raises(ValueError, match="triangle"):
        io.sample_surface(io.Mesh(v, [[0, 1, 9]]), 10)
    bad = "v 0 0 0\nv 1 0 0\nf 1 2 3\n"
    _expect_file_format_error(tmp_path / "bad.obj", "refers to vertex 3 of 2", mesh=True, data=bad)


@needs_real
def test_real_scene_and_objects():
    scene = io.read_cloud_data(REAL / "scenes" / "mosd" / "learn33.pcd", keep_invalid=True)
    assert (scene.width, scene.height) == (640, 480)
    nan = np.isnan(scene.points).any(axis=1)
    np.testing.assert_array_equal(scene.labels == 0, nan)
    assert set(np.unique(scene.labels[~nan]) // 10) >= {0, 2}
    stereo = io.read_cloud_data(REAL / "scenes" / "pcl_table_scene_mug_stereo_textured.pcd")
    assert stereo.points.shape[0] == 640 * 480 - 97920
    assert stereo.colors.shape == stereo.points.shape
    pliers = io.read_mesh(REAL / "objects" / "pliers" / "workshop_pliers_mesh_mm.ply", scale=0.001)
    extent = pliers.vertices.max(axis=0) - pliers.vertices.min(axis=0)
    assert 0.15 < extent.max() < 0.35
    labelled = io.read_cloud_data(
        REAL / "objects" / "pliers" / "workshop_pliers_points_m.ply", label_field="segmentation"
    )
    assert labelled.points.shape == (2000, 3) and labelled.labels.shape == (2000,)
    cups = [io.read_mesh(p) for p in sorted((REAL / "objects" / "cups").glob("ycb_065-*_cups.obj"))]
    widths = [np.ptp(c.vertices[:, :2], axis=0).max() for c in cups]
    assert widths == sorted(widths)  # 065-a ... 065-i grow in size


def test_mesh_type_methods_pickle_and_bad_triangles():
    # A unit cube, wound counter-clockwise seen from outside: volume 1, outward face normals, areas 1/2.
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    f = np.array(CUBE_TRIANGLES)
    cube = io.Mesh(v, f)
    np.testing.assert_array_equal(cube.faces, cube.triangles)  # trimesh's name for the same array
    assert cube.faces.dtype == np.int32
    assert cube.volume == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(cube.face_areas, np.full(12, 0.5), rtol=1e-12)
    np.testing.assert_allclose(cube.face_normals[:2], [[0, 0, -1], [0, 0, -1]], atol=1e-12)
    np.testing.assert_allclose(cube.face_normals[2:4], [[0, 0, 1], [0, 0, 1]], atol=1e-12)
    # Every normal points away from the centre: outward.
    centres = v[f].mean(axis=1)
    assert (np.einsum("ij,ij->i", cube.face_normals, centres - 0.5) > 0).all()
    # Inward winding: the volume changes sign. A zero-area triangle has a zero normal.
    assert io.Mesh(v, f[:, ::-1]).volume == pytest.approx(-1.0, rel=1e-12)
    sliver = io.Mesh(v, [[0, 1, 1]])
    np.testing.assert_array_equal(sliver.face_normals, [[0, 0, 0]])
    assert sliver.face_areas[0] == 0.0
    # transformed: a rigid pose moves the vertices (R v + t, summed in that order) and keeps the triangles.
    c, s = np.cos(0.3), np.sin(0.3)
    T = np.array([[c, -s, 0, 0.1], [s, c, 0, -0.2], [0, 0, 1, 0.3], [0, 0, 0, 1]])
    moved = cube.transformed(T)
    expected = np.stack([T[r, 0] * v[:, 0] + T[r, 1] * v[:, 1] + T[r, 2] * v[:, 2] + T[r, 3] for r in range(3)], 1)
    np.testing.assert_array_equal(moved.vertices, expected)
    np.testing.assert_array_equal(moved.triangles, f)
    assert moved.volume == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError, match="T"):
        cube.transformed(np.diag([2.0, 1, 1, 1]))  # a scaling is not a pose
    # Pickling keeps both arrays exactly.
    back = pickle.loads(pickle.dumps(moved))
    np.testing.assert_array_equal(back.vertices, moved.vertices)
    np.testing.assert_array_equal(back.triangles, moved.triangles)
    # Bad triangles name what is wrong, also an index that int32 would wrap into range.
    with pytest.raises(ValueError, match="refers to vertex 4294967296 of 8"):
        io.Mesh(v, [[0, 1, 2**32]])
    with pytest.raises(ValueError, match="refers to vertex -1 of 8"):
        io.Mesh(v, [[0, 1, -1]])
    with pytest.raises(ValueError, match="integer vertex indices"):
        io.Mesh(v, [[0.0, 1.5, 2.0]])
    with pytest.raises(ValueError, match=r"\(F, 3\)"):
        io.Mesh(v, [[0, 1]])
