"""Clearing a physics pile (graspxfer.sim.clearing, issue 29): plan, execute in physics, remove
the picked object, resettle, re-render, repeat."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo (the [sim] extra) not installed")

import graspxfer as gx  # noqa: E402
from graspxfer import demo, sim  # noqa: E402
from graspxfer.sim import clearing, pile  # noqa: E402

SEED, N = 4, 4  # a 4-object pile of the demo meshes: 4 picks in 4 attempts (one object leaning) when written


@pytest.fixture(scope="module")
def meshes():
    return pile.pile_meshes()


@pytest.fixture(scope="module")
def scene(meshes):
    return pile.pile_scene(meshes, n=N, seed=SEED)


@pytest.fixture(scope="module")
def planner(scene):
    d = sim.make_demo(seed=0, n_per_category=0)
    config = demo.demo_config(scene.T_camera_world)
    return gx.Planner(demo.demo_database(d.templates), gx.Robot.fanuc_lr_mate_200id_7l(), config), config.gripper


@pytest.fixture(scope="module")
def cleared(scene, planner, meshes):
    return clearing.clear_pile(scene, planner[0], meshes=meshes, gripper=planner[1], noise_seed=SEED)


def test_the_piles_own_convex_pieces_are_found_for_every_object(scene, meshes):
    pieces = clearing.pile_pieces(scene.objects, meshes)
    assert sorted(pieces) == sorted(o.label for o in scene.objects)
    for o in scene.objects:
        v = np.asarray(o.mesh.vertices)
        hull = np.vstack(pieces[o.label])
        # Pieces of the scaled mesh: within 2 mm of its extent (the grid's inset and overlap).
        assert np.abs(hull.min(axis=0) - v.min(axis=0)).max() < 0.002, o.name
        assert np.abs(hull.max(axis=0) - v.max(axis=0)).max() < 0.002, o.name


def test_render_pile_gives_the_pile_scenes_images_back(scene):
    again = clearing.render_pile(scene.objects, scene.T_world_camera, scene.K, 640, 480, [SEED, 31])
    np.testing.assert_array_equal(again.labels, scene.labels)
    np.testing.assert_array_equal(np.isnan(again.depth), np.isnan(scene.depth))
    np.testing.assert_array_equal(np.nan_to_num(again.depth), np.nan_to_num(scene.depth))
    np.testing.assert_array_equal(again.rgb, scene.rgb)
    # Without the first object: its label is gone and the pixels it hid show the table or another.
    rest = scene.objects[1:]
    less = clearing.render_pile(rest, scene.T_world_camera, scene.K, 640, 480, [SEED, 31, 1])
    gone = scene.objects[0].label
    assert (scene.labels == gone).sum() > 100 and (less.labels == gone).sum() == 0
    assert set(np.unique(less.labels)) <= {0} | {o.label for o in rest}


def test_a_small_pile_is_cleared_attempt_by_attempt(scene, cleared):
    r = cleared
    assert r.objects == len(scene.objects) == N
    assert 1 <= len(r.attempts) <= N + 3
    assert 0 <= r.cleared <= r.objects and r.cleared >= 2  # 4 when this was written
    assert r.success_per_attempt == pytest.approx(r.cleared / len(r.attempts))
    assert r.clearance == pytest.approx(r.cleared / N)
    assert sum(r.failures().values()) + r.cleared == len(r.attempts)
    assert all(a.reason in clearing.REASONS + (clearing.PICKED,) for a in r.attempts)
    # Every object is accounted for once: picked, fallen off while settling, or still there.
    labels = [lab for _, lab in r.removed]
    assert len(set(labels)) == len(labels)
    assert len(r.removed) + len(r.fell) + len(r.remaining) == N
    assert not set(labels) & {o.label for o in r.remaining}
    # A picked object is on no later render and the pile shrinks by one per pick.
    for k, a in enumerate(r.attempts):
        if a.reason == clearing.PICKED:
            assert a.label in a.visible and 0.5 < a.share <= 1.0
            for later in r.attempts[k + 1 :]:
                assert a.label not in later.visible
                assert later.remaining <= a.remaining - 1
    assert r.stopped in (
        "the table is empty",
        "nothing planned",
        "3 failed attempts in a row",  # the default max_failures with retry_elsewhere
        f"{N + 3} attempts made",
    )
    assert all(a.avoided >= 0 for a in r.attempts) and not r.attempts[0].avoided and not r.attempts[0].exhausted
    d = r.to_dict()
    assert d["cleared"] == r.cleared and len(d["attempts"]) == len(r.attempts)


def test_the_clearing_is_deterministic_for_the_seed(scene, planner, cleared, meshes):
    again = clearing.clear_pile(scene, planner[0], meshes=meshes, gripper=planner[1], noise_seed=SEED, max_attempts=2)
    assert len(again.attempts) == min(2, len(cleared.attempts))
    for a, b in zip(again.attempts, cleared.attempts):
        assert (a.reason, a.target, a.label, a.visible, a.neighbours) == (
            b.reason,
            b.target,
            b.label,
            b.visible,
            b.neighbours,
        )
        assert a.share == b.share


def _stand_in_plan(centroids, scores, order=None):
    """A ScenePlan-like object: plans with these choice scores (-inf: nothing executable) on
    segments with these centroids (plan i on segment order[i]), each grasp 5 cm in front of its
    segment's centroid."""
    from types import SimpleNamespace as NS

    order = list(range(len(scores))) if order is None else order
    objects = []
    for k in order:
        T = np.eye(4)
        T[:3, 3] = np.asarray(centroids[k], float) - [0.0, 0.0, 0.05]
        objects.append(NS(T_camera_grasp=T))
    segs = [NS(centroid=np.asarray(c, float)) for c in centroids]
    return NS(objects=objects, object_indices=order, choice_scores=list(scores), segmentation=NS(objects=segs))


def test_the_retry_keeps_the_planners_order_away_from_earlier_failures():
    # Segment k at x = 10 cm * k; plan i is on segment order[i] (planning order is not segment order).
    centroids = [[0.1 * k, 0.0, 0.7] for k in range(5)]
    order = [4, 2, 0, 3, 1]
    # plan_scene's scores (ScenePlan.choice_scores): 100 uncovered + 10 transferred + rank score
    scores = [
        110.3,  # 0, segment 4: transferred
        110.5,  # 1, segment 2: transferred, the planner's choice
        100.8,  # 2, segment 0: sampled
        -np.inf,  # 3, segment 3: not executable, never counted
        10.9,  # 4, segment 1: transferred but lies under another
    ]
    r = _stand_in_plan(centroids, scores, order)
    for by in clearing.AVOID_BY:
        at = [clearing.target_point(r, i, by) for i in range(len(scores))]  # plan i's point
        assert np.allclose(at[1], np.asarray(centroids[2]) - ([0, 0, 0.05] if by == "grasp" else 0.0))
        choose = functools.partial(clearing.choose_plan, by=by)
        assert choose(r) == (1, 0)
        assert choose(r, [at[1]]) == (0, 1)  # the next transferred, uncovered one
        assert choose(r, [at[1], at[0]]) == (2, 2)  # uncovered but sampled before covered
        assert choose(r, [at[1], at[0], at[2]]) == (4, 3)  # the covered one last
        assert choose(r, [at[i] for i in (0, 1, 2, 4)]) == (-1, 4)
        assert choose(r, [at[3]]) == (1, 0)  # a failure where nothing is executable changes nothing
        # The radius: a failure 2.9 cm from the chosen plan's point is the same target, 3.1 cm is not.
        assert choose(r, [at[1] + [0.0, 0.029, 0.0]]) == (0, 1)
        assert choose(r, [at[1] + [0.0, 0.031, 0.0]]) == (1, 0)
        assert choose(r, [at[1] + [0.0, 0.031, 0.0]], radius=0.04) == (0, 1)
    # The grasp 5 cm from the segment's centroid: a failure at one is not near the other.
    seg1 = clearing.target_point(r, 1)  # by segment, the default
    assert np.allclose(seg1, centroids[2])
    assert clearing.choose_plan(r, [seg1]) == (0, 1)
    assert clearing.choose_plan(r, [seg1], by="grasp") == (1, 0)
    with pytest.raises(ValueError, match="by"):
        clearing.choose_plan(r, [seg1], by="label")
    # A tie goes to the plan planned first, as in plan_scene.
    tie = _stand_in_plan(centroids[:2], [100.4, 100.4])
    first = clearing.target_point(tie, 0)
    assert clearing.choose_plan(tie) == (0, 0) and clearing.choose_plan(tie, [first]) == (1, 1)


def test_the_retrys_choice_without_failures_is_the_planners(scene, planner):
    r = planner[0].plan_scene(scene.points(), colors=scene.colors())
    config = planner[0].config
    assert config.plan_all_objects and r.ok()
    # plan_scene's own scores: what it chose by (the first planned of the highest), -inf where nothing
    # is executable; 100 for an object no other lies on, 10 for a transferred grasp, plus its rank score.
    scores = list(r.choice_scores)
    assert len(scores) == len(r.objects) and scores.index(max(scores)) == r.chosen_object
    for i, p in enumerate(r.objects):
        if not p.ok():
            assert scores[i] == -np.inf
            continue
        covered = bool(r.covered) and r.covered[r.object_indices[i]] > config.max_covered
        rule = (
            p.candidates[p.chosen].rank_score
            + (10.0 if config.prefer_known and p.source == "transferred" else 0.0)
            + (0.0 if config.prefer_accessible and covered else 100.0)
        )
        assert scores[i] == pytest.approx(rule, abs=1e-12)
    assert json.loads(r.to_json())["objects"][r.chosen_object]["choice_score"] == pytest.approx(max(scores))
    assert clearing.choose_plan(r) == (r.chosen_object, 0)
    c = r.chosen_object
    executable = [j for j, p in enumerate(r.objects) if p.ok()]
    for by in clearing.AVOID_BY:
        i, avoided = clearing.choose_plan(r, [clearing.target_point(r, c, by)], by=by)
        assert avoided >= 1 and i != c and (i in executable or len(executable) == avoided)
    # A planner that stops at the first good object is copied with plan_all_objects on, else as it was.
    assert clearing._planning_everything(planner[0]) is planner[0]
    first = gx.PlannerConfig.from_json(config.to_json())
    first.plan_all_objects = False
    every = clearing._planning_everything(gx.Planner(planner[0].database, planner[0].robot, first))
    assert every.config.plan_all_objects and every.config.to_json() == config.to_json()


def test_gripper_boxes_reaching_into_a_neighbour_are_found():
    g = gx.GripperModel()
    T = np.eye(4)
    # Width 40 mm: fingers 10 mm thick centred at y = +-30 mm, from z = -40 mm to the tip at +10 mm,
    # the palm 70 mm deep behind them.
    between = np.array([[0.0, 0.0, 0.0]])
    in_finger = np.array([[0.0, 0.030, -0.02]])
    skin = np.array([[0.0, 0.0349, -0.02]])  # 0.1 mm inside the finger's outer face
    behind = np.array([[0.0, 0.0, -0.15]])  # behind the palm (z -110 to -40 mm): in the approach sweep only
    clouds = {"a": between, "b": in_finger, "c": skin, "d": behind}
    assert clearing.neighbour_hits(g, T, 0.04, clouds) == ["b"]
    assert clearing.neighbour_hits(g, T, 0.04, clouds, depth=0.0) == ["b", "c"]
    assert clearing.neighbour_hits(g, T, 0.04, clouds, sweep=0.1) == ["b", "d"]
    moved = np.eye(4)
    moved[:3, 3] = [0.5, 0.0, 0.0]
    assert clearing.neighbour_hits(g, moved, 0.04, clouds) == []


def test_what_lies_between_the_pads_is_measured_by_its_surface_area():
    from graspxfer.sim.meshes import _box

    g = gx.GripperModel()  # pads 22 mm wide (x), from 40 mm behind the grasp to the tips 10 mm past it
    cube = _box([0.02, 0.02, 0.02], np.eye(4))  # 20 mm: 24 cm^2 of surface
    p, each = clearing.area_samples(cube, 3000)
    assert p.shape == (3000, 3) and each * 3000 == pytest.approx(6 * 4e-4)
    assert np.abs(p).max() <= 0.01 + 1e-12
    assert np.array_equal(clearing.area_samples(cube, 3000)[0], p)  # the same points every call

    def at(x, y, z):
        return p + [x, y, z], each

    # Opened for 40 mm about the cube 5 mm behind the grasp: all of it lies between the pads.
    samples = {1: at(0.0, 0.0, -0.005), 2: at(0.0, 0.0, 0.1), 3: at(0.0, 0.05, 0.0)}
    out = clearing.between_fingers(g, np.eye(4), 0.04, samples)
    assert set(out) == {1} and out[1] == pytest.approx(24e-4, rel=1e-9)
    # Half of it outside the opening (y from 10 to 30 mm against the pads' inner faces at 20 mm):
    # the part inside, 40 % of the top, bottom and front, back faces plus one side face.
    out = clearing.between_fingers(g, np.eye(4), 0.04, {1: at(0.0, 0.02, -0.005)})
    assert out[1] == pytest.approx(4 * 0.5 * 4e-4 + 4e-4, rel=0.1)
    # Beyond the tips (z > 10 mm) or past the pads' width (|x| > 11 mm): nothing between them.
    assert clearing.between_fingers(g, np.eye(4), 0.04, {1: at(0.0, 0.0, 0.021)}) == {}
    assert clearing.between_fingers(g, np.eye(4), 0.04, {1: at(0.03, 0.0, 0.0)}) == {}


def test_resettle_lets_an_object_left_in_the_air_fall_onto_the_table():
    from graspxfer.sim.meshes import _box

    box = _box([0.04, 0.04, 0.04], np.eye(4))
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.06]  # 4 cm above the table
    on = np.eye(4)
    on[:3, 3] = [0.2, 0.0, 0.02]  # resting on it
    objs = [pile.PileObject("air", box, T, np.ones(3), 1), pile.PileObject("rest", box, on, np.ones(3), 2)]
    out = clearing.resettle(objs)
    assert [o.name for o in out] == ["air", "rest"] and [o.label for o in out] == [1, 2]
    assert out[0].T_world_object[2, 3] == pytest.approx(0.02, abs=0.002)
    assert np.abs(out[1].T_world_object[:3, 3] - on[:3, 3]).max() < 0.002


def test_how_far_the_gripper_reaches_into_the_table():
    g, o = gx.GripperModel(), sim.SimOptions()
    down = np.eye(4)
    down[:3, :3] = np.diag([1.0, -1.0, -1.0])  # approaching straight down; finger tips 10 mm past the grasp
    down[2, 3] = 0.02
    assert clearing.table_depth(g, down, 0.04, o) == pytest.approx(-0.01)
    down[2, 3] = 0.005
    assert clearing.table_depth(g, down, 0.04, o) == pytest.approx(0.005)
    up = np.eye(4)  # from below: the palm (110 mm behind) and the 50 mm pre-grasp
    up[2, 3] = 0.05
    assert clearing.table_depth(g, up, 0.04, o) == pytest.approx(0.11)


def test_an_object_held_up_by_nothing_leans_and_one_on_the_table_does_not():
    from graspxfer.sim.meshes import _box

    box = _box([0.04, 0.04, 0.04], np.eye(4))
    T = np.eye(4)
    T[2, 3] = 0.03
    assert clearing.leans(pile.PileObject("air", box, T, np.ones(3), 1))
    T[2, 3] = 0.02
    assert not clearing.leans(pile.PileObject("rest", box, T, np.ones(3), 1))
