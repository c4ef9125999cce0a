"""Built-in demo data: counts, sizes, determinism, taught grasps on their meshes, sensor density,
noise, partial views, variation within and between categories, scenes, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from graspxfer import sim

VOXEL = 0.005

TEMPLATE_GRASPS = {
    "cup": {"handle", "rim_front", "rim_left", "rim_right"},
    "wrench": {"shaft_middle", "shaft_large_end", "shaft_small_end"},
    "pliers": {"handle_a", "handle_b", "handle_a_end", "handle_b_end", "handles_both"},
    "cable_adapter": {"connector_a", "connector_b", "cable_middle", "cable_near_a"},
    "toy_manipulator": {"link1", "link2", "link3"},
    "toy_humanoid": {"torso", "head", "left_upper_arm", "right_upper_arm", "left_thigh", "right_thigh"},
}


@pytest.fixture(scope="module")
def demo() -> sim.DemoSet:
    return sim.make_demo(seed=0, n_per_category=20)


def by_category(demo: sim.DemoSet, category: str) -> list[sim.TestObject]:
    return [o for o in demo.test_objects if o.category == category]


def to_frame(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


def line_hits(mesh: sim.Mesh, origin: np.ndarray, direction: np.ndarray):
    """Every crossing of the infinite line origin + s * direction with the mesh: (s, normal . dir).

    An oracle independent of sim.ray_cast: plane intersection, then inside-edge tests.
    """
    v = mesh.vertices[mesh.faces]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    den = n @ direction
    ok = np.abs(den) > 1e-14
    s = np.where(ok, np.einsum("ij,ij->i", n, v[:, 0] - origin) / np.where(ok, den, 1.0), np.nan)
    p = origin + s[:, None] * direction
    inside = ok.copy()
    for a, b in ((0, 1), (1, 2), (2, 0)):
        edge = np.einsum("ij,ij->i", np.cross(v[:, b] - v[:, a], p - v[:, a]), n)
        inside &= edge >= -1e-12 * np.einsum("ij,ij->i", n, n)
    unit = n / np.linalg.norm(n, axis=1, keepdims=True)
    return s[inside], (unit @ direction)[inside]


def diameter(vertices: np.ndarray) -> float:
    dirs = np.random.default_rng(0).normal(size=(400, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    proj = vertices @ dirs.T
    return float((proj.max(axis=0) - proj.min(axis=0)).max())


def test_counts_and_names(demo):
    assert sim.CATEGORIES == ("cup", "wrench", "pliers", "cable_adapter", "toy_manipulator", "toy_humanoid")
    assert [t.category for t in demo.templates] == list(sim.CATEGORIES)
    assert len(demo.test_objects) == 6 * 20
    for c in sim.CATEGORIES:
        objs = by_category(demo, c)
        assert len(objs) == 20
        assert [o.name for o in objs] == [f"{c}_{i:02d}" for i in range(20)]
        np.testing.assert_array_equal(objs[0].T_camera_table, demo.T_camera_table)


def test_template_grasps_named_and_well_formed(demo):
    for t in demo.templates:
        assert {g.name for g in t.grasps} == TEMPLATE_GRASPS[t.category], t.category
        for g in t.grasps:
            R = g.pose[:3, :3]
            np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
            assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
            np.testing.assert_allclose(R[:, 0], np.cross(R[:, 1], R[:, 2]), atol=1e-12)
            np.testing.assert_array_equal(g.pose[3], [0, 0, 0, 1])
            assert 0.01 < g.width <= 0.085
            assert g.tags


def test_object_sizes_within_5_to_25_cm(demo):
    meshes = [t.mesh for t in demo.templates] + [o.mesh for o in demo.test_objects]
    d = np.array([diameter(m.vertices) for m in meshes])
    assert d.min() >= 0.05 and d.max() <= 0.25, (d.min(), d.max())
    for c in sim.CATEGORIES:
        dc = np.array([diameter(o.mesh.vertices) for o in by_category(demo, c)])
        assert dc.std() > 0.003, c  # sizes really vary


def test_meshes_closed_and_outward(demo):
    meshes = [t.mesh for t in demo.templates] + [o.mesh for o in demo.test_objects[::7]]
    for m in meshes:
        f = m.faces
        assert f.min() >= 0 and f.max() < len(m.vertices)
        directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        keys = directed[:, 0] * len(m.vertices) + directed[:, 1]
        rev = directed[:, 1] * len(m.vertices) + directed[:, 0]
        assert len(np.unique(keys)) == len(keys)  # every directed edge once: consistent winding
        assert np.isin(rev, keys).all()  # and its opposite exists: watertight
        assert m.volume > 0


def test_every_taught_grasp_is_antipodal_on_its_mesh(demo):
    tol = 0.001
    for t in demo.templates:
        for g in t.grasps:
            c, y, z = g.pose[:3, 3], g.pose[:3, 1], g.pose[:3, 2]
            h = g.width / 2
            s, cos = line_hits(t.mesh, c, y)
            # The pads close from +-width/2: the first surface each meets is within the opening
            # and faces it (outward normal towards the pad).
            pos = s[(s > 0) & (s <= h + tol)]
            neg = s[(s < 0) & (s >= -h - tol)]
            assert len(pos) and len(neg), (t.category, g.name)
            assert cos[s == pos.max()][0] > np.cos(np.deg2rad(30)), (t.category, g.name)
            assert cos[s == neg.min()][0] < -np.cos(np.deg2rad(30)), (t.category, g.name)
            # Approach: the palm 5 cm back along -z is outside (its line backwards meets nothing)
            # and the pads' paths from the palm plane to their start are free.
            palm = c - 0.05 * z
            back, _ = line_hits(t.mesh, palm, -z)
            assert not np.any(back > 0), (t.category, g.name)
            for sign in (1, -1):
                start = c + sign * (h + tol) * y - 0.05 * z
                sf, _ = line_hits(t.mesh, start, z)
                assert not np.any((sf > 0) & (sf < 0.05)), (t.category, g.name, sign)
            res = sim.check_antipodal(t.mesh, g.pose, g.width)
            assert res.ok and res.approach_clear
            gap = np.linalg.norm(res.contacts[0] - res.contacts[1])
            assert gap <= g.width and gap > 0.001
            assert np.all(res.normal_angles <= np.arctan(0.5))


def test_ground_truth_grasps_on_test_objects(demo):
    total = expected = 0
    for o in demo.test_objects:
        assert len(o.grasps) >= 1, o.name
        names = [g.name for g in o.grasps]
        assert set(names) <= TEMPLATE_GRASPS[o.category] and len(set(names)) == len(names)
        for g in o.grasps:
            assert sim.check_antipodal(o.mesh, g.pose, g.width).ok, (o.name, g.name)
        total += len(o.grasps)
        expected += len(TEMPLATE_GRASPS[o.category])
    assert total / expected > 0.85


def test_check_antipodal_rejects_bad_grasps(demo):
    cup = demo.templates[0]
    g = next(g for g in cup.grasps if g.name == "handle")
    narrow = sim.check_antipodal(cup.mesh, g.pose, 0.004)  # narrower than the handle tube
    assert not narrow.ok
    moved = g.pose.copy()
    moved[:3, 3] += 0.05 * moved[:3, 2]  # centre pushed 5 cm into the cup along the approach
    assert not sim.check_antipodal(cup.mesh, moved, g.width).ok
    with pytest.raises(ValueError, match="width"):
        sim.check_antipodal(cup.mesh, g.pose, -1.0)
    with pytest.raises(ValueError, match="pose"):
        sim.check_antipodal(cup.mesh, np.eye(3), 0.03)


def test_ray_cast_known_box():
    box = sim.meshes._box([0.2, 0.1, 0.04], np.eye(4))
    o = np.array([[-1.0, 0, 0], [0, 0, 1.0], [0.05, 0.02, 0.0], [0, 1.0, 1.0]])
    d = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0], [0, 0, 1]])
    t, f = sim.ray_cast(box, o, d)
    np.testing.assert_allclose(t[:3], [0.9, 0.98, 0.03], atol=1e-12)
    assert t[3] == np.inf and f[3] == -1
    np.testing.assert_allclose(box.face_normals[f[:3]], [[-1, 0, 0], [0, 0, 1], [0, 1, 0]], atol=1e-12)
    assert box.volume == pytest.approx(0.2 * 0.1 * 0.04, rel=1e-12)


def test_deterministic_by_seed():
    runs = [(c, "full") for c in sim.CATEGORIES] + [("pliers", "stereo"), ("cup", "partial")]
    for c, view in runs:
        a = sim.make_test_set(c, 1, seed=5, view=view)[0]
        b = sim.make_test_set(c, 1, seed=5, view=view)[0]
        np.testing.assert_array_equal(a.cloud, b.cloud)
        np.testing.assert_array_equal(a.normals, b.normals)
        np.testing.assert_array_equal(a.T_camera_object, b.T_camera_object)
        np.testing.assert_array_equal(a.mesh.vertices, b.mesh.vertices)
        other = sim.make_test_set(c, 1, seed=6, view=view)[0]
        assert other.cloud.shape != a.cloud.shape or not np.array_equal(other.cloud, a.cloud)
    t1, t2 = sim.make_template("cable_adapter", 3), sim.make_template("cable_adapter", 3)
    np.testing.assert_array_equal(t1.cloud, t2.cloud)
    np.testing.assert_array_equal(t1.grasps[0].pose, t2.grasps[0].pose)
    s1, s2 = sim.scene_cloud(["cup", "wrench"], seed=2), sim.scene_cloud(["cup", "wrench"], seed=2)
    np.testing.assert_array_equal(s1.cloud, s2.cloud)
    np.testing.assert_array_equal(s1.labels, s2.labels)


def test_test_set_prefix_matches_full_set(demo):
    for c in ("cup", "toy_humanoid"):
        few = sim.make_test_set(c, 3, seed=0)
        for x, y in zip(few, by_category(demo, c)[:3]):
            np.testing.assert_array_equal(x.cloud, y.cloud)


def assert_same_test_object(a: sim.TestObject, b: sim.TestObject) -> None:
    assert (a.category, a.name) == (b.category, b.name)
    for x, y in (
        (a.cloud, b.cloud),
        (a.normals, b.normals),
        (a.T_camera_object, b.T_camera_object),
        (a.T_camera_table, b.T_camera_table),
        (a.mesh.vertices, b.mesh.vertices),
        (a.mesh.faces, b.mesh.faces),
    ):
        assert x.dtype == y.dtype
        np.testing.assert_array_equal(x, y)  # bit for bit, not approximately
    assert [(g.name, g.width, g.tags) for g in a.grasps] == [(g.name, g.width, g.tags) for g in b.grasps]
    for g, h in zip(a.grasps, b.grasps):
        np.testing.assert_array_equal(g.pose, h.pose)


def test_make_test_object_is_element_i_of_the_test_set(demo):
    # The demo's set (seed 0, full view) object by object, as the demo's workers make them.
    for c in sim.CATEGORIES:
        for i in (0, 7, 19):
            assert_same_test_object(sim.make_test_object(c, i, 0), by_category(demo, c)[i])
    # Other views, seeds, sensor settings and a moved camera.
    T_ct = sim.default_T_camera_table() @ sim.meshes._pose(sim.meshes._rot([0, 0, 1], 0.3), [0.02, -0.01, 0.0])
    for c, view, kw in (
        ("pliers", "stereo", dict(baseline=0.08)),
        ("cup", "partial", {}),
        ("toy_humanoid", "full", dict(voxel=0.004, noise=0.0005, T_camera_table=T_ct)),
    ):
        few = sim.make_test_set(c, 3, seed=4, view=view, **kw)
        for i, o in enumerate(few):
            assert_same_test_object(sim.make_test_object(c, i, 4, view=view, **kw), o)
    assert_same_test_object(sim.make_test_object("wrench", np.int64(2), 4), sim.make_test_set("wrench", 3, 4)[2])
    with pytest.raises(ValueError, match="i:"):
        sim.make_test_object("cup", -1)
    with pytest.raises(ValueError, match="i:"):
        sim.make_test_object("cup", 1.0)
    with pytest.raises(ValueError, match="category.*'mug'"):
        sim.make_test_object("mug", 0)


def test_objects_rest_on_the_table_in_view(demo):
    T_table_camera = np.linalg.inv(demo.T_camera_table)
    assert T_table_camera[2, 3] > 0.3  # camera above the table
    for o in demo.test_objects:
        T_table_object = T_table_camera @ o.T_camera_object
        R = T_table_object[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        z = to_frame(T_table_object, o.mesh.vertices)[:, 2]
        assert z.min() == pytest.approx(0.0, abs=1e-9)
        assert np.all(o.cloud[:, 2] > 0.3)  # in front of the camera
    flipped = [
        o
        for o in demo.test_objects
        if o.category in ("wrench", "pliers", "toy_humanoid")
        and (np.linalg.inv(demo.T_camera_table) @ o.T_camera_object)[2, 2] < 0
    ]
    assert len(flipped) >= 5  # some rest on their other face


def test_clouds_lie_on_their_meshes_with_even_spacing():
    for c in sim.CATEGORIES:
        for o in sim.make_test_set(c, 3, seed=1, noise=0.0):
            p = to_frame(np.linalg.inv(o.T_camera_object), o.cloud)
            dense, dense_n = sim.sensor._surface_samples(o.mesh, np.random.default_rng(0), 0.001)
            dist, idx = cKDTree(dense).query(p)
            # A voxel centroid lies within the voxel's reach of the surface it averages.
            assert np.quantile(dist, 0.95) < 0.4 * VOXEL and dist.max() < 0.9 * VOXEL, c
            nn, _ = cKDTree(p).query(p, k=2)
            assert nn[:, 1].min() >= VOXEL / 2 - 1e-12, c
            assert 0.55 * VOXEL < np.median(nn[:, 1]) < 1.0 * VOXEL, c
            # Normals are unit and agree with the outward mesh normal nearby.
            n_obj = o.normals @ np.linalg.inv(o.T_camera_object)[:3, :3].T
            np.testing.assert_allclose(np.linalg.norm(o.normals, axis=1), 1.0, atol=1e-9)
            assert np.mean(np.einsum("ij,ij->i", n_obj, dense_n[idx]) > 0.5) > 0.85, c


def test_noise_has_the_requested_std():
    for noise in (0.001, 0.003):
        clean = sim.make_test_set("cup", 2, seed=2, noise=0.0)
        noisy = sim.make_test_set("cup", 2, seed=2, noise=noise)
        diff = np.vstack([b.cloud - a.cloud for a, b in zip(clean, noisy)])
        assert diff.std() == pytest.approx(noise, rel=0.05)
        assert np.abs(diff.mean(axis=0)).max() < 0.1 * noise
        np.testing.assert_array_equal(clean[0].normals, noisy[0].normals)


def test_partial_view_is_a_smaller_one_sided_subset():
    for c in sim.CATEGORIES:
        full = sim.make_test_set(c, 3, seed=4, noise=0.0)
        stereo = sim.make_test_set(c, 3, seed=4, view="stereo", noise=0.0)
        part = sim.make_test_set(c, 3, seed=4, view="partial", noise=0.0)
        for f, s, p in zip(full, stereo, part):
            assert len(p.cloud) < len(f.cloud), c
            assert len(p.cloud) <= len(s.cloud) * 1.02, c
            d, _ = cKDTree(f.cloud).query(p.cloud)
            # Every partial point is near a point of the full cloud (voxel centroids of a subset).
            assert np.quantile(d, 0.95) < 0.7 * VOXEL and d.max() < 1.5 * VOXEL, c
            # Normals face the camera at the origin of the camera frame.
            assert np.all(np.einsum("ij,ij->i", p.normals, -p.cloud) >= 0), c
            np.testing.assert_array_equal(p.T_camera_object, f.T_camera_object)
    ratio = np.mean([len(p.cloud) / len(f.cloud) for f, p in zip(full, part)])
    assert 0.2 < ratio < 0.9


def test_templates_in_object_frame_match_their_mesh(demo):
    for t in demo.templates:
        assert t.cloud.shape[1] == 3 and t.cloud.shape == t.normals.shape
        assert len(t.cloud) > 150
        dense, _ = sim.sensor._surface_samples(t.mesh, np.random.default_rng(0), 0.001)
        d, _ = cKDTree(dense).query(t.cloud)
        assert np.quantile(d, 0.95) < 0.4 * VOXEL + 3e-3  # noise 1 mm on top of the voxel
        obj = sim.make_object(t.category, variant="template")
        np.testing.assert_array_equal(obj.mesh.vertices, t.mesh.vertices)
        assert [g.name for g in obj.grasps] == [g.name for g in t.grasps]


def shape_descriptor(cloud: np.ndarray) -> np.ndarray:
    """Rotation-invariant size descriptor: principal spreads, extents, how full the footprint is."""
    c = cloud - cloud.mean(axis=0)
    ev, vec = np.linalg.eigh(np.cov(c.T))
    ev, vec = ev[::-1], vec[:, ::-1]
    ext = np.ptp(c @ vec, axis=0)
    fill = len(c) * VOXEL**2 / (ext[0] * ext[1])
    return np.r_[np.sqrt(ev), ext / 4, 0.02 * fill]


def test_variation_within_smaller_than_between_categories(demo):
    D = {c: np.array([shape_descriptor(o.cloud) for o in by_category(demo, c)]) for c in sim.CATEGORIES}
    off = ~np.eye(20, dtype=bool)
    for c in sim.CATEGORIES:
        intra = np.linalg.norm(D[c][:, None] - D[c][None], axis=-1)[off]
        assert intra.min() > 1e-4, c  # no two test objects are the same
        for o in sim.CATEGORIES:
            if o != c:
                inter = np.linalg.norm(D[c][:, None] - D[o][None], axis=-1)
                assert intra.mean() < inter.mean(), (c, o, intra.mean(), inter.mean())


def test_shape_parameters_vary_with_seed():
    a = sim.make_object("wrench", 1).params
    b = sim.make_object("wrench", 2).params
    assert a.keys() == b.keys() and a["length"] != b["length"]
    pl = [sim.make_object("pliers", k).params["opening"] for k in range(30)]
    assert min(pl) == 0.0 and max(pl) > np.deg2rad(20)  # closed and open pliers


def test_scene_cloud():
    cats = ["cup", "wrench", "toy_manipulator", "cable_adapter"]
    sc = sim.scene_cloud(cats, seed=3)
    assert sc.cloud.shape == sc.normals.shape and len(sc.labels) == len(sc.cloud)
    assert set(np.unique(sc.labels)) == {-1, 0, 1, 2, 3}
    assert [o.category for o in sc.objects] == cats
    for i, o in enumerate(sc.objects):
        np.testing.assert_array_equal(o.cloud, sc.cloud[sc.labels == i])
        assert len(o.cloud) > 50
        p = to_frame(np.linalg.inv(o.T_camera_object), o.cloud)
        dense, _ = sim.sensor._surface_samples(o.mesh, np.random.default_rng(0), 0.001)
        assert np.quantile(cKDTree(dense).query(p)[0], 0.95) < 0.4 * VOXEL + 3e-3
    T_table_camera = np.linalg.inv(sc.T_camera_table)
    table = to_frame(T_table_camera, sc.cloud[sc.labels == -1])
    assert np.abs(table[:, 2]).max() < 0.006 and np.abs(table[:, 2]).mean() < 0.0015
    bg = to_frame(T_table_camera, sc.background)
    assert len(bg) > len(table)  # objects hide part of the table
    assert np.abs(bg[:, :2]).max(axis=0) == pytest.approx([0.3, 0.225], abs=0.01)
    # Objects do not overlap: their footprints on the table are apart.
    feet = [to_frame(T_table_camera, o.cloud)[:, :2] for o in sc.objects]
    for i in range(len(feet)):
        for j in range(i + 1, len(feet)):
            assert cKDTree(feet[i]).query(feet[j])[0].min() > 0.004


def test_sense_mesh_matches_test_set_geometry():
    obj = sim.make_object("cup", 7)
    T = np.eye(4)
    T[:2, 3] = [0.05, -0.02]
    cloud, normals = sim.sense_mesh(obj.mesh, T @ obj.T_table_object, noise=0.0)
    p = to_frame(np.linalg.inv(sim.default_T_camera_table() @ T @ obj.T_table_object), cloud)
    dense, _ = sim.sensor._surface_samples(obj.mesh, np.random.default_rng(0), 0.001)
    assert cKDTree(dense).query(p)[0].max() < 0.9 * VOXEL
    assert len(cloud) > 800 and normals.shape == cloud.shape


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="category.*'mug'"):
        sim.make_test_set("mug")
    with pytest.raises(ValueError, match="view"):
        sim.make_test_set("cup", 1, view="side")
    with pytest.raises(ValueError, match="voxel"):
        sim.make_template("cup", voxel=0.0)
    with pytest.raises(ValueError, match="noise"):
        sim.make_test_set("cup", 1, noise=-0.001)
    with pytest.raises(ValueError, match="variant"):
        sim.make_object("cup", 0, variant="big")
    with pytest.raises(ValueError, match="n:"):
        sim.make_test_set("cup", -1)
    with pytest.raises(ValueError, match="T_camera_table"):
        sim.make_test_set("cup", 1, T_camera_table=np.eye(3))
    # A camera pose that is not rigid rendered a silently wrong scene.
    with pytest.raises(ValueError, match="T_camera_table: the last row"):
        sim.make_demo(0, 1, T_camera_table=2 * np.eye(4))
    with pytest.raises(ValueError, match="T_camera_table: the rotation part is not a rotation"):
        sim.make_test_set("cup", 1, T_camera_table=np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="T_camera_table: not all finite"):
        sim.sense_mesh(sim.make_object("cup", 0).mesh, np.eye(4), T_camera_table=np.full((4, 4), np.nan))
    with pytest.raises(ValueError, match="categories"):
        sim.scene_cloud(["cup"], table_size=(0.05, 0.05))


def test_scene_cloud_arrangements_touch_and_stack():
    """Clutter with ground truth: "touching" slides each object against the others until their
    footprints are within a 2 mm cell; "stacked" rests the last object on top of the first."""
    cats = ["cup", "toy_humanoid", "pliers"]

    def table_vertices(scene, k):
        o = scene.objects[k]
        T = np.linalg.inv(scene.T_camera_table) @ o.T_camera_object
        return o.mesh.vertices @ T[:3, :3].T + T[:3, 3]

    def footprint_gap(a, b):  # smallest horizontal distance between two vertex sets
        return cKDTree(a[:, :2]).query(b[:, :2])[0].min()

    for seed in (0, 1):
        apart = sim.scene_cloud(cats, seed=seed)
        touching = sim.scene_cloud(cats, seed=seed, arrangement="touching")
        for scene in (apart, touching):
            assert all(int((np.asarray(scene.labels) == k).sum()) > 20 for k in range(3))
        for k in (1, 2):
            others = np.vstack([table_vertices(touching, j) for j in range(k)])
            # within a few mm of an object placed before it (vertices are sparser than the 2 mm grid)
            assert footprint_gap(others, table_vertices(touching, k)) < 0.012
        # the same categories, members and order: only the placement differs
        assert [o.category for o in touching.objects] == cats
        stacked = sim.scene_cloud(cats, seed=seed, arrangement="stacked")
        bottom, top = table_vertices(stacked, 0), table_vertices(stacked, 2)
        # the pliers rest on the cup: lifted above the table by at least most of the cup's height
        assert top[:, 2].min() > 0.8 * bottom[:, 2].max() - 0.01
        assert np.linalg.norm(top[:, :2].mean(axis=0) - bottom[:, :2].mean(axis=0)) < 0.05
    with pytest.raises(ValueError, match="arrangement"):
        sim.scene_cloud(cats, arrangement="piled")
    with pytest.raises(ValueError, match="stacked"):
        sim.scene_cloud(["cup"], arrangement="stacked")
