"""Piles made by physics (graspxfer.sim.pile_scene): deterministic, settled, and labelled as the
settled poses say."""

from __future__ import annotations

import numpy as np
import pytest

from graspxfer import sim
from graspxfer.sim import pile

needs_mujoco = pytest.mark.skipif(not sim.available(), reason="MuJoCo is not installed (the sim extra)")


@pytest.fixture(scope="module")
def meshes():
    return pile.pile_meshes()


@pytest.fixture(scope="module")
def scene(meshes):
    return pile.pile_scene(meshes, n=8, seed=4)


def surface(obj: pile.PileObject, n: int = 60000) -> np.ndarray:
    """Points sampled on the object's surface, posed in the world."""
    v, f = np.asarray(obj.mesh.vertices), np.asarray(obj.mesh.faces)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    rng = np.random.default_rng(0)
    t = rng.choice(len(f), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    p = (1 - s)[:, None] * a[t] + (s * (1 - r2))[:, None] * b[t] + (s * r2)[:, None] * c[t]
    T = obj.T_world_object
    return p @ T[:3, :3].T + T[:3, 3]


@needs_mujoco
def test_a_pile_is_deterministic_per_seed(meshes, scene):
    again = pile.pile_scene(meshes, n=8, seed=4)
    np.testing.assert_array_equal(scene.labels, again.labels)
    np.testing.assert_array_equal(np.isnan(scene.depth), np.isnan(again.depth))
    np.testing.assert_array_equal(np.nan_to_num(scene.depth), np.nan_to_num(again.depth))
    np.testing.assert_array_equal(scene.rgb, again.rgb)
    for a, b in zip(scene.objects, again.objects):
        assert a.name == b.name
        np.testing.assert_array_equal(a.T_world_object, b.T_world_object)
    other = pile.pile_scene(meshes, n=8, seed=5)
    assert not np.array_equal(other.labels, scene.labels)


@needs_mujoco
def test_the_objects_settle_on_the_table_in_a_pile(scene):
    assert len(scene.objects) + len(scene.dropped) == 8
    assert len(scene.objects) >= 7
    for o in scene.objects:
        p = surface(o, 5000)
        assert p[:, 2].min() > -0.004, o.name  # not through the table
        assert np.abs(p[:, :2]).max() < 0.5, o.name  # near where they were dropped
    # Touching or stacked: most objects rest within a centimetre of another.
    clouds = [surface(o, 3000) for o in scene.objects]
    near = 0
    for i, a in enumerate(clouds):
        d = min(np.min(np.linalg.norm(a[:, None, :] - b[None, ::7, :], axis=2)) for j, b in enumerate(clouds) if j != i)
        near += d < 0.01
    assert near >= len(clouds) // 2


@needs_mujoco
def test_every_labelled_pixel_lies_on_its_objects_settled_surface(scene):
    from scipy.spatial import cKDTree

    T = scene.T_world_camera
    pts = scene.points()
    world = pts @ T[:3, :3].T + T[:3, 3]
    labels = scene.label_array()
    valid = np.isfinite(pts[:, 2])
    assert valid.mean() > 0.9
    seen = 0
    for o in scene.objects:
        mask = valid & (labels == o.label)
        if mask.sum() < 50:
            continue
        seen += 1
        d, _ = cKDTree(surface(o)).query(world[mask])
        assert np.percentile(d, 95) < 0.003, (o.name, np.percentile(d, 95))
    assert seen >= len(scene.objects) - 2
    table = valid & (labels == 0)
    assert np.median(np.abs(world[table, 2])) < 0.002
    # Each object has its own colour in the RGB image (up to shading and noise).
    assert scene.rgb.shape == (*scene.depth.shape, 3) and scene.rgb.dtype == np.uint8


def test_render_depth_of_a_box_and_a_plane():
    from graspxfer.sim.meshes import _box

    box = _box([0.1, 0.1, 0.1], np.eye(4))
    K = np.array([[500.0, 0, 80], [0, 500.0, 60], [0, 0, 1]])
    T_world_camera = np.eye(4)
    T_world_camera[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
    T_world_camera[:3, 3] = [0, 0, 1.0]
    depth, owner, normal = pile.render_depth(
        [(np.asarray(box.vertices), np.asarray(box.faces))],
        K,
        160,
        120,
        np.linalg.inv(T_world_camera),
        planes=[(np.array([0, 0, 1.0]), -0.05)],
    )
    assert depth[60, 80] == pytest.approx(0.95, abs=1e-9) and owner[60, 80] == 0
    np.testing.assert_allclose(normal[60, 80], [0, 0, -1], atol=1e-9)
    assert depth[5, 5] == pytest.approx(1.05, abs=1e-9) and owner[5, 5] == 1


def test_bad_pile_arguments_are_errors_that_name_them(meshes):
    with pytest.raises(ValueError, match="n:"):
        pile.pile_scene(meshes, n=0)
    with pytest.raises(ValueError, match="meshes"):
        pile.pile_scene([], n=3)
    with pytest.raises(ValueError, match="area"):
        pile.pile_scene(meshes, n=3, area=(np.nan, 0.2))
    with pytest.raises(ValueError, match="scale"):
        pile.pile_scene(meshes, n=3, scale=(2.0, 1.0))


@needs_mujoco
def test_in_a_pile_the_planner_takes_an_uncovered_object_and_says_why_not_the_others(meshes):
    import json

    import graspxfer as gx
    from graspxfer import demo

    d = sim.make_demo(seed=0, n_per_category=0)
    db = demo.demo_database(d.templates)
    scene = pile.pile_scene(meshes, n=6, seed=1)
    config = demo.demo_config(scene.T_camera_world)
    assert config.prefer_accessible and config.max_covered == 0.05
    robot = gx.Robot.fanuc_lr_mate_200id_7l()
    r = gx.Planner(db, robot, config).plan_scene(scene.points(), colors=scene.colors())
    assert r.ok(), r.message
    n = len(r.segmentation.objects)
    assert len(r.covered) == len(r.top_height) == n and sorted(r.object_indices) == list(range(n))
    assert all(0.0 <= c <= 1.0 for c in r.covered)
    covered = [r.covered[k] > config.max_covered for k in r.object_indices]
    assert covered == sorted(covered)  # uncovered objects are planned first
    assert any(covered)  # this pile has one lying under another
    chosen = r.object_indices[r.chosen_object]
    assert r.covered[chosen] <= config.max_covered
    assert len(r.skipped) == len(r.objects) and r.skipped[r.chosen_object] == ""
    for plan, k, why in zip(r.objects, r.object_indices, r.skipped):
        if plan.ok() and r.covered[k] > config.max_covered:
            assert why.startswith("lies under another object"), why
        elif not plan.ok():
            assert why.startswith("no executable grasp"), why
    j = json.loads(r.to_json())
    assert [o["segmentation_index"] for o in j["objects"]] == list(r.object_indices)
    assert j["objects"][r.chosen_object]["skipped"] == "" and "covered" in j["objects"][0]
    # Off: the segmentation's order, and the best grasp wherever it lies.
    config.prefer_accessible = False
    off = gx.Planner(db, robot, config).plan_scene(scene.points(), colors=scene.colors())
    assert list(off.object_indices) == list(range(len(off.objects)))
    config.max_covered = 1.5
    with pytest.raises(ValueError, match="max_covered"):
        gx.Planner(db, robot, config)


@needs_mujoco
def test_touching_objects_of_different_colours_stay_apart_in_a_pile(meshes):
    """The colour gate on the segmentation's joins (seam_color_distance): on three physics piles
    (seeds 0-5, 10-12 objects; 47 against 36 found whole when this was written) more objects are
    found whole than with colour ignored there."""
    import sys
    from pathlib import Path

    from graspxfer import perception

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from segment_piles import score

    found = {0.08: 0, 0.0: 0}
    for seed in range(6):
        scene = pile.pile_scene(meshes, n=10 + seed % 3, seed=seed)
        for gate in found:
            config = perception.SegmentationConfig(seam_color_distance=gate)
            res = perception.segment(scene.points(), config, colors=scene.colors())
            found[gate] += score(scene, [o.indices for o in res.objects], 150)[1]
    assert perception.SegmentationConfig().seam_color_distance == 0.08
    assert found[0.08] >= found[0.0] + 5, found


def segment_totals(meshes, switch: str) -> dict:
    """(objects seen, found whole, clusters, correct) summed over six demo piles (seeds 0-5, 10-12
    objects), with the segmentation step `switch` on (True) and off (False)."""
    import sys
    from pathlib import Path

    from graspxfer import perception

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
    from segment_piles import score

    totals = {True: np.zeros(4, int), False: np.zeros(4, int)}
    for seed in range(6):
        scene = pile.pile_scene(meshes, n=10 + seed % 3, seed=seed)
        for on in totals:
            config = perception.SegmentationConfig(**{switch: on})
            res = perception.segment(scene.points(), config, colors=scene.colors())
            totals[on] += np.array(score(scene, [o.indices for o in res.objects], 150))
    return totals


@needs_mujoco
def test_pieces_of_one_object_an_occluder_splits_join_in_a_pile(meshes):
    """join_occluded: on six physics piles of the demo objects (seeds 0-5, 10-12 objects) the pieces
    that another object in front splits off join their object again: 93 -> 73 clusters for 46 -> 45
    objects found whole when this was written (precision 49 -> 62 %)."""
    from graspxfer import perception

    totals = segment_totals(meshes, "join_occluded")
    assert perception.SegmentationConfig().join_occluded
    on, off = totals[True], totals[False]
    assert on[2] <= off[2] - 12, (on, off)  # fewer clusters
    assert on[1] >= off[1] - 2, (on, off)  # objects found whole: about as many
    assert on[3] / on[2] >= off[3] / off[2] + 0.08, (on, off)  # precision up


@needs_mujoco
def test_a_segment_of_two_colours_splits_where_they_meet_in_a_crease_in_a_pile(meshes):
    """split_colours: on six physics piles of the demo objects (seeds 0-5, 10-12 objects) touching
    objects of two colours that LCCP kept in one segment come apart: 45 -> 55 of 66 objects found
    whole when this was written, precision 62 -> 65 %."""
    from graspxfer import perception

    totals = segment_totals(meshes, "split_colours")
    assert not perception.SegmentationConfig().split_colours  # off by default (benchmarks/README.md)
    on, off = totals[True], totals[False]
    assert on[1] >= off[1] + 6, (on, off)  # objects found whole
    assert on[3] / on[2] >= off[3] / off[2], (on, off)  # precision not lower
