"""The cell around the planner (issue 28): calibration files in, MoveIt-shaped grasps out."""

from __future__ import annotations

import json
import os
import threading

import numpy as np
import pytest

import graspxfer
from graspxfer import cell, cli, demo, sim

T_CT = sim.default_T_camera_table()
T_BC = demo.T_BASE_TABLE @ np.linalg.inv(T_CT)

# An easy_handeye2 eye-on-base result as easy_handeye2 writes it (its YAML layout and key order).
CALIB = """parameters:
  name: cell3_eob
  calibration_type: eye_on_base
  robot_base_frame: base_link
  robot_effector_frame: tool0
  tracking_base_frame: camera_link
  tracking_marker_frame: aruco_marker
  freehand_robot_movement: true
  move_group_namespace: /
  move_group: manipulator
transform:
  translation:
    x: 0.512
    y: -0.034
    z: 0.871
  rotation:
    x: 0.6853
    y: -0.7129
    z: 0.1123
    w: -0.1003
"""


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


# ---------------------------------------------------------------------------- calibration files


def strip_times(j):
    if isinstance(j, dict):
        return {k: strip_times(v) for k, v in j.items() if k not in ("timings_s", "seconds")}
    if isinstance(j, list):
        return [strip_times(v) for v in j]
    return j


def close(a, b, where="plan"):
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), where
        for k in a:
            close(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            close(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert abs(a - b) <= 1e-9 * max(1.0, abs(a)), (where, a, b)
    else:
        assert a == b, (where, a, b)


def test_an_easy_handeye2_calibration_is_T_base_camera_with_its_frames(tmp_path):
    p = tmp_path / "cell3_eob.calib"
    p.write_text(CALIB)
    t = cell.read_transform(p, "base_link", "camera_link")
    q = np.array([0.6853, -0.7129, 0.1123, -0.1003])
    q /= np.linalg.norm(q)  # the file's quaternion is normalised, not refused
    x, y, z, w = q
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(t.matrix[:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(t.matrix[:3, 3], [0.512, -0.034, 0.871])
    assert (t.parent, t.child, t.format) == ("base_link", "camera_link", "easy_handeye2")
    assert abs(np.linalg.det(t.matrix[:3, :3]) - 1) < 1e-12
    # Written back as easy_handeye2 writes it, read again: the same pose to the last bits.
    cell.write_easy_handeye_calib(tmp_path / "again.calib", t.matrix, "base_link", "camera_link")
    again = cell.read_transform(tmp_path / "again.calib")
    np.testing.assert_allclose(again.matrix, t.matrix, atol=1e-15)


def test_calibration_frames_and_kinds_are_checked(tmp_path):
    p = tmp_path / "c.calib"
    p.write_text(CALIB)
    with pytest.raises(graspxfer.ConfigError, match="from frame 'base_link', expected 'camera_link'.*inverse"):
        cell.read_transform(p, "camera_link", "base_link")
    with pytest.raises(graspxfer.ConfigError, match="to frame 'camera_link', expected 'cam2'"):
        cell.read_transform(p, "base_link", "cam2")
    (tmp_path / "eih.calib").write_text(CALIB.replace("eye_on_base", "eye_in_hand"))
    with pytest.raises(graspxfer.ConfigError, match="eye_in_hand calibration.*T_effector_camera"):
        cell.read_transform(tmp_path / "eih.calib")


def test_ros_transforms_in_every_written_form_agree():
    T = np.eye(4)
    T[:3, :3] = rot_z(np.pi / 2)
    T[:3, 3] = [0.4, -0.1, 0.9]
    q = [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]
    forms = {
        "quaternion args": f"0.4 -0.1 0.9 {q[0]} {q[1]} {q[2]} {q[3]} base_link camera_link",
        "flags": f"--x 0.4 --y -0.1 --z 0.9 --qz {q[2]} --qw {q[3]} --frame-id base_link --child-frame-id camera_link",
        "rpy flags": f"--x 0.4 --y -0.1 --z 0.9 --yaw {np.pi / 2} --frame-id base_link --child-frame-id camera_link",
        "old positional ypr": f"0.4 -0.1 0.9 {np.pi / 2} 0 0 base_link camera_link",
        "TransformStamped": (
            "header:\n  stamp:\n    sec: 12\n    nanosec: 5\n  frame_id: base_link\n"
            "child_frame_id: camera_link\ntransform:\n  translation:\n    x: 0.4\n    y: -0.1\n"
            f"    z: 0.9\n  rotation:\n    x: 0.0\n    y: 0.0\n    z: {q[2]}\n    w: {q[3]}\n"
        ),
        "TFMessage": (
            "transforms:\n- header: {frame_id: world}\n  child_frame_id: base_link\n  transform:\n"
            "    translation: {x: 0, y: 0, z: 0}\n    rotation: {x: 0, y: 0, z: 0, w: 1}\n"
            "- header:\n    frame_id: base_link  # the one asked for\n  child_frame_id: camera_link\n"
            "  transform:\n    translation: {x: 0.4, y: -0.1, z: 0.9}\n"
            f"    rotation: {{x: 0, y: 0, z: {q[2]}, w: {q[3]}}}\n"
        ),
        "matrix": " ".join(repr(float(v)) for v in T.reshape(-1)),
        "json matrix": json.dumps(T.reshape(-1).tolist()),
    }
    for name, text in forms.items():
        t = cell.parse_transform(text, name, "base_link", "camera_link")
        np.testing.assert_allclose(t.matrix, T, atol=1e-12, err_msg=name)
    # A TFMessage of several transforms without the frames to pick one is refused, naming them.
    with pytest.raises(graspxfer.ConfigError, match="2 transforms \\(world -> base_link, base_link -> camera_link\\)"):
        cell.parse_transform(forms["TFMessage"], "tf")


@pytest.mark.parametrize(
    "text,match",
    [
        ("0 0 0 0 0 0 0", "quaternion .* is zero"),
        ("0 0 0 nan 0 0 1", "4 finite numbers"),
        ("0 0 nan 0 0 0 1", "translation"),
        ("1 0 0 0 0 2 0 0 0 0 1 0 0 0 0 1", "not a rotation"),
        ("1 0 0 0 0 1 0 0 0 0 -1 0 0 0 0 1", "not a rotation"),  # a reflection
        ("1 0 0 0 0 1 0 0 0 0 1 0 1 0 0 1", "last row"),
        ("1 2 3", "expected 16 numbers"),
        ("--x 1 --speed 3", "unknown option --speed"),
        ("transform:\n  translation: &a {x: 1, y: 2, z: 3}\n", "anchors"),
        ("transform:\n\ttranslation: {x: 1}\n", "tab"),
        ("transform:\n  translation: {x: 1, y: 2, z: 3}\n  rotation: {x: 0, y: 0, z: 0}\n", "missing w"),
        ("transform:\n  translation: {x: one, y: 2, z: 3}\n  rotation: {x: 0, y: 0, z: 0, w: 1}\n", "translation.x"),
        ("hello: world\n", "expected an easy_handeye2 calibration"),
    ],
)
def test_a_transform_that_is_not_a_pose_is_a_config_error_naming_what(text, match):
    with pytest.raises(graspxfer.ConfigError, match=match):
        cell.parse_transform(text, "T.txt")


def test_transform_files_are_read_bounded(tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text("a: 1\n" * 300000)
    with pytest.raises(graspxfer.ConfigError, match="at most 1048576 are read"):
        cell.read_transform(big)
    fifo = tmp_path / "fifo.calib"
    os.mkfifo(fifo)
    out = []
    th = threading.Thread(target=lambda: out.append(pytest.raises(graspxfer.ConfigError, cell.read_transform, fifo)))
    th.start()
    th.join(10)
    assert not th.is_alive(), "reading a FIFO hung"
    assert "not a regular file" in str(out[0].value)


def test_plan_takes_a_calibration_file_and_plans_as_with_the_matrix(tmp_path):
    db = tmp_path / "db"
    demo.demo_database([sim.make_template(c) for c in ("cup", "wrench")]).save(str(db))
    scene = sim.scene_cloud(["cup"], seed=2)
    graspxfer.io.write_cloud(tmp_path / "scene.pcd", scene.cloud)
    cell.write_easy_handeye_calib(tmp_path / "cell.calib", T_BC)
    base = ["plan", "--scene", str(tmp_path / "scene.pcd"), "--templates", str(db)]
    pose = " ".join(repr(float(v)) for v in T_BC.reshape(-1))
    assert cli.main(base + ["--T-base-camera", pose, "--out", str(tmp_path / "a.json")]) in (0, 1)
    assert cli.main(
        base
        + [
            "--T-base-camera",
            str(tmp_path / "cell.calib"),
            "--calib-frames",
            "base_link",
            "camera_link",
            "--out",
            str(tmp_path / "b.json"),
        ]
    ) in (0, 1)
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("a.json", "b.json"))
    assert a["status"] == "ok"
    close(strip_times(a), strip_times(b))  # the same plan, up to the rounding of the quaternion round trip
    # The wrong frames: one line, exit 2.
    assert (
        cli.main(base + ["--T-base-camera", str(tmp_path / "cell.calib"), "--calib-frames", "world", "camera_link"])
        == 2
    )


# ---------------------------------------------------------------------------- MoveIt-shaped output


@pytest.fixture(scope="module")
def demo_plans():
    d = sim.make_demo(seed=0, n_per_category=1, view="partial")
    config = demo.demo_config(d.T_camera_table)
    planner = graspxfer.Planner(demo.demo_database(d.templates), graspxfer.Robot.fanuc_lr_mate_200id_7l(), config)
    plans = [planner.plan(np.ascontiguousarray(o.cloud), np.ascontiguousarray(o.normals)) for o in d.test_objects]
    return config, plans


def test_moveit_output_validates_field_by_field_and_is_the_planned_flange_pose(demo_plans):
    config, plans = demo_plans
    ok = [p for p in plans if p.ok()]
    assert len(ok) >= 5
    for p in ok:
        m = p.to_moveit(config, base_frame="base_link", flange_frame="link_6", finger_joints=("left", "right"))
        assert m["grasps"] and len(m["detections"]) == 1
        for g in m["grasps"]:
            cell.check_message(g, "moveit_msgs/Grasp", "grasp")
        cell.check_message(m["detections"][0], "vision_msgs/Detection3D", "detection")
        g = m["grasps"][0]
        pose = g["grasp_pose"]["pose"]
        T = np.eye(4)
        T[:3, :3] = cell.quaternion_to_matrix([pose["orientation"][k] for k in "xyzw"])
        T[:3, 3] = [pose["position"][k] for k in "xyz"]
        np.testing.assert_allclose(T, np.asarray(p.T_base_flange), atol=1e-12)
        assert g["grasp_pose"]["header"]["frame_id"] == "base_link"
        assert g["grasp_posture"]["joint_names"] == ["left", "right"]
        assert g["grasp_posture"]["points"][0]["positions"] == [p.grasp.width / 2] * 2
        assert g["pre_grasp_posture"]["points"][0]["positions"] == [config.gripper.max_opening / 2] * 2
        # The approach is the gripper's +z, in the flange frame.
        d = g["pre_grasp_approach"]["direction"]
        np.testing.assert_allclose([d["vector"][k] for k in "xyz"], np.asarray(config.T_flange_grasp)[:3, 2])
        assert d["header"]["frame_id"] == "link_6"
        assert g["pre_grasp_approach"]["desired_distance"] == config.orientation_search.approach_distance
        assert m["detections"][0]["results"][0]["hypothesis"]["class_id"] == p.category
        size = m["detections"][0]["bbox"]["size"]
        assert 0.01 < max(size.values()) < 0.5  # the object's box, metres
    # Other valid candidates follow the chosen one, best rank first, through T_flange_grasp.
    many = max(ok, key=lambda p: sum(c.rank_score >= 0 for c in p.candidates))
    grasps = many.to_moveit(config)["grasps"]
    assert [g["grasp_quality"] for g in grasps[1:]] == sorted((g["grasp_quality"] for g in grasps[1:]), reverse=True)


def test_check_message_names_a_wrong_field(demo_plans):
    config, plans = demo_plans
    g = next(p for p in plans if p.ok()).to_moveit(config)["grasps"][0]
    g["grasp_pose"]["pose"]["orientation"].pop("w")
    with pytest.raises(ValueError, match="grasp.grasp_pose.pose.orientation: .*missing \\['w'\\]"):
        cell.check_message(g, "moveit_msgs/Grasp", "grasp")
    g["grasp_pose"]["pose"]["orientation"]["w"] = "1"
    with pytest.raises(ValueError, match="orientation.w: expected float64"):
        cell.check_message(g, "moveit_msgs/Grasp", "grasp")


def test_plan_format_moveit_on_the_command_line(tmp_path):
    db = tmp_path / "db"
    demo.demo_database([sim.make_template("cup")]).save(str(db))
    scene = sim.scene_cloud(["cup"], seed=2)
    graspxfer.io.write_cloud(tmp_path / "scene.pcd", scene.cloud)
    pose = " ".join(repr(float(v)) for v in T_BC.reshape(-1))
    rc = cli.main(
        [
            "plan",
            "--scene",
            str(tmp_path / "scene.pcd"),
            "--templates",
            str(db),
            "--T-base-camera",
            pose,
            "--format",
            "moveit",
            "--base-frame",
            "lrmate_base",
            "--out",
            str(tmp_path / "m.json"),
        ]
    )
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["format"] == "graspxfer-moveit" and m["base_frame"] == "lrmate_base"
    for g in m["grasps"]:
        cell.check_message(g, "moveit_msgs/Grasp")
    for x in m["detections"]:
        cell.check_message(x, "vision_msgs/Detection3D")
    assert len(m["detections"]) >= 1
    assert (rc == 0) == bool(m["grasps"])


# ---------------------------------------------------------------------------- steering the grasps


def plan_all(config, d):
    planner = graspxfer.Planner(demo.demo_database(d.templates), graspxfer.Robot.fanuc_lr_mate_200id_7l(), config)
    return [planner.plan(np.ascontiguousarray(o.cloud), np.ascontiguousarray(o.normals)) for o in d.test_objects]


@pytest.fixture(scope="module")
def steer_demo():
    return sim.make_demo(seed=0, n_per_category=2, view="partial")


def approach_in_base(plan):
    return np.asarray(plan.T_base_grasp)[:3, 2]


def test_an_approach_cone_keeps_every_chosen_grasp_inside_it(steer_demo):
    config = demo.demo_config(steer_demo.T_camera_table)
    free = plan_all(config, steer_demo)
    config.orientation_search.approach_cone_axis = np.array([0.0, 0.0, -1.0])
    config.orientation_search.approach_cone_angle = np.radians(30)
    plans = plan_all(config, steer_demo)
    ok = [p for p in plans if p.ok()]
    assert len(ok) >= len(plans) // 2
    for p in ok:
        angle = np.degrees(np.arccos(np.clip(approach_in_base(p) @ [0, 0, -1], -1, 1)))
        assert angle <= 30 + 1e-6, (p.category, angle)
    # Without the cone some chosen grasps lie outside it: the option changed what was chosen.
    outside = [
        p for p in free if p.ok() and np.arccos(np.clip(approach_in_base(p) @ [0, 0, -1], -1, 1)) > np.radians(30)
    ]
    assert outside, "every unconstrained grasp was already within 30 degrees of straight down"


def test_a_minimum_elevation_and_an_impossible_cone_say_why(steer_demo):
    config = demo.demo_config(steer_demo.T_camera_table)
    config.orientation_search.min_approach_elevation = np.radians(45)
    for p in plan_all(config, steer_demo):
        if p.ok():  # the gripper comes from at least 45 degrees above the base's xy plane
            assert -approach_in_base(p)[2] >= np.sin(np.radians(45)) - 1e-9
    config = demo.demo_config(steer_demo.T_camera_table)
    config.orientation_search.approach_cone_axis = np.array([0.0, 0.0, 1.0])  # from under the table: never possible
    config.orientation_search.approach_cone_angle = np.radians(10)
    plans = plan_all(config, steer_demo)
    assert not any(p.ok() for p in plans)
    reasons = [
        c.reason
        for p in plans
        if p.status == "no_feasible_grasp"
        for c in p.orientation_search.candidates
        if not c.skipped
    ]
    assert reasons and all("outside the approach limits" in r for r in reasons), reasons[:3]
    searched = [c for p in plans for c in p.orientation_search.candidates if not c.skipped]
    assert sum(c.outside_limits for c in searched) >= 0.9 * sum(c.samples_evaluated for c in searched)


@pytest.mark.parametrize(
    "key,value",
    [
        ("approach_cone_angle", 0.0),
        ("approach_cone_angle", 4.0),
        ("min_approach_elevation", 2.0),
        ("approach_cone_axis", "[0, .nan, 1]"),
    ],
)
def test_approach_limits_out_of_range_fail_at_load_naming_the_field(tmp_path, key, value):
    p = tmp_path / "c.yaml"
    p.write_text(f"orientation_search:\n  {key}: {value}\n")
    with pytest.raises((graspxfer.ConfigError, ValueError), match=f"orientation_search.{key}"):
        graspxfer.PlannerConfig.load(p)


# ---------------------------------------------------------------------------- keep-out boxes


def test_a_keep_out_box_is_an_obstacle_of_the_collision_scene():
    from graspxfer import collision

    cloud = np.random.default_rng(0).uniform(-0.02, 0.02, (300, 3))
    box = collision.KeepOutBox(center=np.array([0.0, 0.0, -0.12]), extents=np.array([0.05, 0.05, 0.05]))
    plain = graspxfer.collision.CollisionScene(cloud, graspxfer.GripperModel(), collision.CollisionSceneOptions())
    opts = collision.CollisionSceneOptions()
    opts.keep_out = [box]
    scene = graspxfer.collision.CollisionScene(cloud, graspxfer.GripperModel(), opts)
    T = np.eye(4)
    T[2, 3] = -0.06  # the palm at about z = -0.1: inside the box; the object stays between the fingers
    wide = 0.08
    free = plain.check(T, wide)
    hit = scene.check(T, wide)
    assert not any(h.obstacle == graspxfer.collision.Obstacle.KeepOut for h in free.hits)
    assert hit.collides and any(h.obstacle == graspxfer.collision.Obstacle.KeepOut for h in hit.hits), hit
    far = np.eye(4)
    far[:3, :3] = np.diag([1.0, -1.0, -1.0])  # approaching from the other side: away from the box
    far[2, 3] = 0.06
    assert not any(h.obstacle == graspxfer.collision.Obstacle.KeepOut for h in scene.check(far, wide).hits)
    with pytest.raises(ValueError, match="keep_out\\[0\\].extents"):
        bad = collision.CollisionSceneOptions()
        bad.keep_out = [collision.KeepOutBox(extents=np.array([0.05, 0.0, 0.05]))]
        graspxfer.collision.CollisionScene(cloud, graspxfer.GripperModel(), bad)


def test_the_planner_keeps_the_gripper_out_of_the_cells_boxes(steer_demo):
    from graspxfer import collision

    config = demo.demo_config(steer_demo.T_camera_table)
    free = plan_all(config, steer_demo)
    p0 = next(p for p in free if p.ok())
    k = free.index(p0)
    # A box (base frame) where the chosen grasp's palm was, 6 cm behind the grasp along its approach.
    T = np.asarray(p0.T_base_grasp)
    centre = T[:3, 3] - 0.09 * T[:3, 2]
    config.keep_out = [collision.KeepOutBox(center=centre, rotation=T[:3, :3], extents=np.array([0.07, 0.07, 0.05]))]
    planner = graspxfer.Planner(
        demo.demo_database(steer_demo.templates), graspxfer.Robot.fanuc_lr_mate_200id_7l(), config
    )
    o = steer_demo.test_objects[k]
    p1 = planner.plan(np.ascontiguousarray(o.cloud), np.ascontiguousarray(o.normals))
    before = np.asarray(p0.T_base_grasp)
    if p1.ok():
        assert not np.allclose(np.asarray(p1.T_base_grasp), before)  # it went elsewhere
        # the gripper at the new grasp and on its approach is clear of the box
        T_cb = np.linalg.inv(np.asarray(config.T_base_camera))
        opts = collision.CollisionSceneOptions()
        opts.keep_out = [
            collision.KeepOutBox(
                center=T_cb[:3, :3] @ centre + T_cb[:3, 3],
                rotation=T_cb[:3, :3] @ T[:3, :3],
                extents=np.array([0.07, 0.07, 0.05]),
            )
        ]
        scene = graspxfer.collision.CollisionScene(np.zeros((0, 3)), config.gripper, opts)
        assert not scene.collides(
            np.asarray(p1.T_camera_grasp), p1.grasp.width, config.orientation_search.approach_distance
        )
    else:
        assert "collision" in p1.message


def test_keep_out_boxes_round_trip_in_config_files_and_are_checked(tmp_path):
    from graspxfer import collision

    cfg = graspxfer.PlannerConfig()
    cfg.keep_out = [
        collision.KeepOutBox(center=np.array([0.5, 0.2, 0.3]), rotation=rot_z(0.3), extents=np.array([0.1, 0.2, 0.3]))
    ]
    for ext in ("yaml", "json"):
        cfg.save(tmp_path / f"c.{ext}")
        back = graspxfer.PlannerConfig.load(tmp_path / f"c.{ext}")
        assert len(back.keep_out) == 1
        np.testing.assert_allclose(back.keep_out[0].rotation, rot_z(0.3), atol=1e-15)
        np.testing.assert_allclose(back.keep_out[0].extents, [0.1, 0.2, 0.3])
    (tmp_path / "bad.yaml").write_text("keep_out:\n  - center: [0.5, 0, 0]\n    extents: [0.1, -0.2, 0.1]\n")
    with pytest.raises((graspxfer.ConfigError, ValueError), match="keep_out\\[0\\].extents"):
        graspxfer.PlannerConfig.load(tmp_path / "bad.yaml")
    (tmp_path / "rot.yaml").write_text(
        "keep_out:\n  - extents: [0.1, 0.1, 0.1]\n    rotation: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]\n"
    )
    with pytest.raises((graspxfer.ConfigError, ValueError), match="keep_out\\[0\\].rotation"):
        graspxfer.PlannerConfig.load(tmp_path / "rot.yaml")
    (tmp_path / "typo.yaml").write_text("keep_out:\n  - extent: [0.1, 0.1, 0.1]\n")
    with pytest.raises(graspxfer.ConfigError, match="keep_out\\[0\\]: unknown field 'extent'"):
        graspxfer.PlannerConfig.load(tmp_path / "typo.yaml")


def test_the_steering_example_of_docs_cell_md_loads(tmp_path):
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "cell.md").read_text()
    (tmp_path / "steer.yaml").write_text(re.findall(r"```yaml\n(.*?)```", text, re.S)[0])
    cfg = graspxfer.PlannerConfig.load(tmp_path / "steer.yaml")
    np.testing.assert_allclose(cfg.orientation_search.approach_cone_axis, [0, 0, -1])
    assert cfg.orientation_search.min_approach_elevation == 0.3 and len(cfg.keep_out) == 1
