"""The whole arm: link meshes where the xacro places them, FK unchanged, STL reading, the arm's
links against the table, keep-out boxes, scene points and themselves, the pick path, and the
planner choosing another grasp when the naive best one's forearm passes through a tall box."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import graspxfer as gx
from graspxfer import Robot
from graspxfer.arm import ArmModel, ArmOptions, ArmScene, LinkPair, arm_path
from graspxfer.kinematics import FANUC_LR_MATE_200ID_7L_URDF, ROBOTS_DIR
from shapes import FANUC_JOINTS, rodrigues

LINKS = ["base_link"] + [f"link_{i}" for i in range(1, 7)]


def xacro_frames(q):
    """T_base_link of base_link .. link_6, composed from the xacro's numbers (shapes.FANUC_JOINTS)."""
    T = np.eye(4)
    out = [T.copy()]
    for (xyz, axis), qi in zip(FANUC_JOINTS, q):
        step = np.eye(4)
        step[:3, :3] = rodrigues(axis, qi)
        step[:3, 3] = xyz
        T = T @ step
        out.append(T.copy())
    return out


def stl_triangles(path):
    """(F, 3, 3) corners of a binary STL, read independently of the library."""
    b = path.read_bytes()
    n = struct.unpack("<I", b[80:84])[0]
    rec = np.frombuffer(b[84 : 84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return rec["v"].astype(float)


@pytest.fixture(scope="module")
def fanuc():
    return Robot.fanuc_lr_mate_200id_7l()


def test_link_meshes_sit_where_the_xacro_places_them(fanuc):
    assert fanuc.link_names[:7] == LINKS and fanuc.has_link_geometry
    geometry = {g.link: g for g in fanuc.link_geometry}
    assert sorted(geometry) == sorted(LINKS)
    for q in (np.zeros(6), np.array([0.4, -0.3, 0.5, 1.1, -0.7, 2.0])):
        ours = fanuc.link_frames(q)
        theirs = xacro_frames(q)
        for k, link in enumerate(LINKS):
            corners = stl_triangles(ROBOTS_DIR / "fanuc_lrmate200id7l" / "collision" / f"{link}.stl")
            g = geometry[link]
            assert g.frame == k and g.shape == gx.kinematics.LinkShape.Mesh
            assert len(g.triangles) == len(corners)
            # the first, the middle and the last triangle's corners, in the base frame both ways
            for t in (0, len(corners) // 2, len(corners) - 1):
                mine = g.vertices[g.triangles[t]]
                np.testing.assert_allclose(mine, corners[t], atol=0)
                placed = (ours[k] @ np.c_[mine, np.ones(3)].T).T[:, :3]
                expected = (theirs[k] @ np.c_[corners[t], np.ones(3)].T).T[:, :3]
                np.testing.assert_allclose(placed, expected, atol=1e-12)


def test_fk_of_the_mesh_carrying_robot_is_unchanged_bit_for_bit(fanuc):
    bare = Robot.from_urdf(FANUC_LR_MATE_200ID_7L_URDF, "base_link", "tool0", link_geometry=False)
    from_file = Robot.from_urdf(FANUC_LR_MATE_200ID_7L_URDF, "base_link", "tool0")
    assert not bare.has_link_geometry and from_file.has_link_geometry
    assert [g.source.startswith("embedded:") for g in fanuc.link_geometry] == [True] * 7
    assert all(g.source.endswith(".stl") and "embedded" not in g.source for g in from_file.link_geometry)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = fanuc.random_configuration(int(rng.integers(1 << 30)))
        assert np.array_equal(fanuc.fk(q), bare.fk(q))
        assert np.array_equal(from_file.fk(q), bare.fk(q))
        np.testing.assert_allclose(fanuc.link_frames(q)[-1], fanuc.fk(q), atol=1e-15)


def test_urdf_collision_primitives_capsules_and_bad_meshes(tmp_path):
    urdf = """<robot name="r"><link name="base"/>
      <link name="l1"><collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><box size="0.1 0.2 0.3"/></geometry></collision>
        <collision><geometry><sphere radius="0.05"/></geometry></collision></link>
      <link name="l2"><collision><geometry><mesh filename="part.stl" scale="0.001 0.001 0.001"/></geometry></collision></link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="0" velocity="0"/></joint>
      <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>
        <limit lower="-1" upper="1" effort="0" velocity="0"/></joint></robot>"""
    # An ASCII STL in millimetres: one long thin triangle pair along x.
    (tmp_path / "part.stl").write_text(
        "solid p\n"
        + "".join(
            f"facet normal 0 0 1\n outer loop\n  vertex {a}\n  vertex {b}\n  vertex {c}\n endloop\nendfacet\n"
            for a, b, c in [("0 0 0", "200 0 0", "200 10 0"), ("0 0 0", "200 10 0", "0 10 5")]
        )
        + "endsolid p\n"
    )
    (tmp_path / "r.urdf").write_text(urdf)
    r = Robot.from_urdf(tmp_path / "r.urdf", "base", "l2")
    shapes = [(g.link, g.shape.name) for g in r.link_geometry]
    assert shapes == [("l1", "Box"), ("l1", "Sphere"), ("l2", "Mesh")]
    np.testing.assert_allclose(r.link_geometry[0].size, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(r.link_geometry[2].vertices.max(0), [0.2, 0.01, 0.005])
    cap = Robot.from_urdf(tmp_path / "r.urdf", "base", "l2", simplification="capsule").link_geometry[2]
    assert cap.shape.name == "Capsule"
    radius, length = cap.size[0], cap.size[1]
    assert 0.19 < length < 0.21 and radius < 0.02
    # every vertex inside the capsule
    v = r.link_geometry[2].vertices
    local = (np.linalg.inv(cap.T_link_geometry) @ np.c_[v, np.ones(len(v))].T).T[:, :3]
    assert np.all(np.linalg.norm(local[:, :2], axis=1) <= radius + 1e-9)
    assert np.all(np.abs(local[:, 2]) <= length / 2 + 1e-9)
    per_link = Robot.from_urdf(tmp_path / "r.urdf", "base", "l2", simplification={"l2": "capsule"}).link_geometry
    assert [g.shape.name for g in per_link] == ["Box", "Sphere", "Capsule"]
    with pytest.raises(gx.ConfigError, match="link_simplification names 'l9'"):
        Robot.from_urdf(tmp_path / "r.urdf", "base", "l2", simplification={"l9": "capsule"})
    # package:// through package_dirs
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "part.stl").write_bytes((tmp_path / "part.stl").read_bytes())
    r2 = Robot.from_urdf_string(
        urdf.replace("part.stl", "package://mypkg/part.stl"),
        "base",
        "l2",
        package_dirs={"mypkg": str(tmp_path / "pkg")},
    )
    assert r2.link_geometry[2].source == str(tmp_path / "pkg" / "part.stl")
    # missing, unknown package, corrupt STL: ConfigError naming the link and the path; skip_missing keeps going
    with pytest.raises(gx.ConfigError, match=r"link 'l2'.*nowhere\.stl"):
        Robot.from_urdf_string(urdf.replace("part.stl", "nowhere.stl"), "base", "l2", base_dir=tmp_path)
    with pytest.raises(gx.ConfigError, match="package 'nopkg' not found"):
        Robot.from_urdf_string(urdf.replace("part.stl", "package://nopkg/part.stl"), "base", "l2")
    (tmp_path / "bad.stl").write_bytes(b"\x00" * 90)
    with pytest.raises(gx.ConfigError, match=r"bad\.stl.*not an STL file"):
        Robot.from_urdf_string(urdf.replace("part.stl", "bad.stl"), "base", "l2", base_dir=tmp_path)
    skipped = Robot.from_urdf_string(
        urdf.replace("part.stl", "bad.stl"), "base", "l2", base_dir=tmp_path, skip_missing=True
    )
    assert len(skipped.link_geometry) == 2 and "bad.stl" in skipped.geometry_warnings[0]
    with pytest.raises(gx.ConfigError, match="box size x must be positive"):
        Robot.from_urdf_string(urdf.replace('size="0.1 0.2 0.3"', 'size="-1 0.2 0.3"'), "base", "l2", base_dir=tmp_path)
    with pytest.raises(ValueError, match="simplification"):
        Robot.from_urdf(tmp_path / "r.urdf", "base", "l2", simplification="hull")
    # the built-in URDF's text loads anywhere: its relative meshes fall back on the embedded copies
    text = Robot.from_urdf_string(Robot.fanuc_lr_mate_200id_7l_urdf(), "base_link", "tool0")
    assert len(text.link_geometry) == 7 and text.disabled_collisions == [("link_2", "link_4")]


def test_read_mesh_reads_binary_and_ascii_stl(tmp_path):
    src = ROBOTS_DIR / "fanuc_lrmate200id7l" / "collision" / "link_6.stl"
    m = gx.io.read_mesh(src)
    corners = stl_triangles(src)
    assert len(m.triangles) == len(corners) and len(m.vertices) < 3 * len(corners)  # corners merged
    ascii_text = (
        "solid x\n"
        + "".join(
            "facet normal 0 0 0\nouter loop\n"
            + "".join(f"vertex {p[0]!r} {p[1]!r} {p[2]!r}\n" for p in t)
            + "endloop\nendfacet\n"
            for t in corners.tolist()
        )
        + "endsolid x\n"
    )
    (tmp_path / "a.stl").write_text(ascii_text)
    a = gx.io.read_mesh(tmp_path / "a.stl")
    np.testing.assert_allclose(a.vertices[a.triangles], m.vertices[m.triangles], atol=1e-7)
    for bad, why in [
        (b"solid x\nvertex 1 2\n", "expected 'vertex x y z'"),
        (b"solid x\nendsolid\n", "no facet"),
        (b"", "empty file"),
        (b"abc", "too short"),
        (b"\x00" * 84 + b"\x01", "not an STL file"),
    ]:
        (tmp_path / "b.stl").write_bytes(bad)
        with pytest.raises(gx.FileFormatError, match=why):
            gx.io.read_mesh(tmp_path / "b.stl")


def test_arm_scene_table_keep_out_points_and_self(fanuc):
    model = ArmModel(fanuc)
    assert model.links == LINKS + ["gripper"]
    allowed = {(p.a, p.b) for p in model.allowed_pairs}
    assert ("link_2", "link_4") in allowed and ("link_1", "link_2") in allowed  # declared; neighbours
    q0 = np.zeros(6)
    table = ArmScene(model, table_plane=np.array([0, 0, 1, 0.0]))
    assert not table.check(q0)
    # a table 0.4 m higher than the base cuts through the upper arm (the base link itself is never checked)
    high = ArmScene(model, table_plane=np.array([0, 0, 1, -0.4]))
    c = high.check(q0)
    assert c and c.obstacle == "table" and c.link in ("link_1", "link_2") and "against the table" in c.describe()
    # a box around the forearm (link_4 spans x 0.09..0.46 m at z ~0.8 m at zero)
    box = gx.collision.KeepOutBox(center=np.array([0.3, 0.0, 0.8]), extents=np.array([0.05, 0.3, 0.05]))
    c = ArmScene(model, keep_out=[box]).check(q0)
    assert c.link == "link_4" and c.obstacle == "keep_out[0]"
    pts = np.random.default_rng(0).uniform([0.25, -0.02, 0.79], [0.35, 0.02, 0.81], (200, 3))
    c = ArmScene(model, points=pts).check(q0)
    assert c.link == "link_4" and c.obstacle == "scene"
    # the upper arm leant far forward, the forearm down into the base: self-collision
    folded = np.array([-2.02, 2.5, -1.03, 0.65, 0.18, -5.56])
    c = ArmScene(model).check(folded)
    assert (c.link, c.obstacle) == ("base_link", "link_4")
    wrist_back = np.array([1.08, -1.56, -1.15, 0.98, -2.08, -4.9])  # the gripper turned into the upper arm
    c = ArmScene(model).check(wrist_back)
    assert (c.link, c.obstacle) == ("link_2", "gripper")
    assert not ArmScene(model, options=ArmOptions(self_collision=False)).check(folded)
    with pytest.raises(ValueError, match="allowed_collisions: no link 'elbow'"):
        ArmModel(fanuc, options=ArmOptions(allowed_collisions=[LinkPair(a="elbow", b="link_2")]))
    with pytest.raises(ValueError, match="lift_height"):
        ArmOptions(lift_height=-1.0)
    with pytest.raises(ValueError, match="q: expected 6"):
        table.check(np.zeros(5))


def test_arm_path_is_continuous_and_reports_blocks(fanuc):
    # straight down onto a point 0.55 m in front, 0.25 m above the table
    T = np.eye(4)
    T[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    T[:3, 3] = [0.55, 0.0, 0.25]
    q = fanuc.ik(T)
    assert q is not None
    model = ArmModel(fanuc)
    scene = ArmScene(model, table_plane=np.array([0, 0, 1, 0.0]))
    approach = np.array([0.0, 0.0, -1.0])
    res = arm_path(fanuc, scene, T, q, approach, 0.05, ArmOptions(lift_height=0.1))
    assert res.ok, res.reason
    t = res.trajectory
    assert t.joint_names == fanuc.joint_names and t.positions.shape[1] == 6 and len(t) >= 16
    np.testing.assert_allclose(t.positions[t.grasp_index], q)
    tcp = t.T_base_tcp
    np.testing.assert_allclose(tcp[0][:3, 3], T[:3, 3] - 0.05 * approach, atol=1e-9)
    np.testing.assert_allclose(tcp[-1][:3, 3], T[:3, 3] + [0, 0, 0.1], atol=1e-9)
    assert np.abs(np.diff(t.positions, axis=0)).max() <= ArmOptions().max_joint_step
    for row, pose in zip(t.positions, tcp):
        np.testing.assert_allclose(fanuc.fk(row), pose, atol=1e-6)
        assert not scene.check(row)
    # a keep-out box over the grasp: the lift runs into it with the forearm or the wrist
    box = gx.collision.KeepOutBox(center=np.array([0.55, 0.0, 0.62]), extents=np.array([0.4, 0.4, 0.1]))
    blocked = arm_path(fanuc, ArmScene(model, keep_out=[box]), T, q, approach, 0.05, ArmOptions(lift_height=0.2))
    assert not blocked.ok and "keep_out[0]" in blocked.reason and blocked.reason.startswith(("lift", "at the grasp"))
    with pytest.raises(ValueError, match="approach: must be a unit vector"):
        arm_path(fanuc, scene, T, q, np.array([0.0, 0.0, -2.0]))
    # The part being picked is an obstacle too, away from the gripper: a rod standing up through
    # the grasp centre runs into the wrist; it is checked at the grasp and on the approach only.
    centre = T[:3, 3] + 0.15 * T[:3, 2]  # the grasp centre, 0.15 m beyond the flange (T_flange_grasp)
    rod = np.c_[np.full(60, 0.55), np.zeros(60), np.linspace(centre[2], centre[2] + 0.6, 60)]
    far = gx.arm.held_part_points(rod, centre, 0.13)
    assert 0 < len(far) < len(rod) and np.all(np.linalg.norm(far - centre, axis=1) > 0.13)
    held = ArmScene(model, points=far)
    r = arm_path(fanuc, scene, T, q, approach, 0.05, ArmOptions(), held=held)
    assert not r.ok and r.reason.startswith("at the grasp: link_") and "against the scene" in r.reason


def tall_box_points(center_xy, top, size=0.08, step=0.01):
    """Points on the surface of a box standing on the table (base frame)."""
    xs = np.arange(-size / 2, size / 2 + 1e-9, step)
    zs = np.arange(0.0, top + 1e-9, step)
    pts = []
    for z in zs:
        for x in xs:
            for y in (-size / 2, size / 2):
                pts += [(x, y, z), (y, x, z)]
    for x in xs:
        for y in xs:
            pts.append((x, y, top))
    return np.array(pts) + [center_xy[0], center_xy[1], 0.0]


def test_planner_avoids_a_tall_box_the_naive_grasps_forearm_passes_through():
    from graspxfer import sim
    from graspxfer.demo import demo_config, demo_database

    d = sim.make_demo(seed=0, n_per_category=1, view="full")
    robot = Robot.fanuc_lr_mate_200id_7l()
    db = demo_database(d.templates)
    obj = next(o for o in d.test_objects if o.category == "cup")
    naive_cfg = demo_config(d.T_camera_table)
    naive_cfg.arm.enabled = False
    naive = gx.Planner(db, robot, naive_cfg).plan(obj.cloud, obj.normals)
    assert naive.ok() and not naive.arm_checked and "were not checked" in naive.message
    # A tall box around the middle of the naive grasp's forearm (link_4), standing on the table.
    T_base_camera = naive_cfg.T_base_camera
    forearm = robot.link_frames(naive.joints)[4] @ np.array([0.3, 0.0, 0.0, 1.0])
    part_base = (T_base_camera[:3, :3] @ obj.cloud.T).T + T_base_camera[:3, 3]
    box = tall_box_points(forearm[:2], forearm[2] + 0.05)
    assert np.min(np.linalg.norm(part_base[:, None, :2] - box[None, :, :2], axis=2)) > 0.03  # beside the part
    model = ArmModel(robot, naive_cfg.gripper, naive_cfg.T_flange_grasp)
    scene = ArmScene(model, table_plane=np.array([0, 0, 1, 0.0]), points=box)
    hit = scene.check(naive.joints)
    assert hit and hit.obstacle == "scene"  # today's planner would execute this
    box_camera = (np.linalg.inv(T_base_camera) @ np.c_[box, np.ones(len(box))].T).T[:, :3]
    cfg = demo_config(d.T_camera_table)
    plan = gx.Planner(db, robot, cfg).plan(obj.cloud, obj.normals, obstacles=box_camera)
    assert plan.ok() and plan.arm_checked, plan.message
    assert not np.allclose(plan.joints, naive.joints)
    assert not scene.check(plan.joints)
    reasons = [c.arm_reason for c in plan.orientation_search.candidates if c.arm_collisions]
    assert reasons and any("against the scene" in r and "link_" in r for r in reasons)
    assert not plan.trajectory.empty
    assert all(not scene.check(row) for row in plan.trajectory.positions)
    np.testing.assert_allclose(plan.trajectory.positions[plan.trajectory.grasp_index], plan.joints)
    import json

    j = json.loads(plan.to_json())
    assert j["arm_checked"] is True and j["trajectory"]["grasp_index"] == plan.trajectory.grasp_index
    np.testing.assert_allclose(j["trajectory"]["positions_rad"], plan.trajectory.positions)
    assert any(c["arm_collisions"] > 0 and "link_" in c["arm_reason"] for c in j["refinement"]["candidates"])
    moveit = plan.to_moveit(cfg)
    traj = moveit["trajectory"]
    gx.cell.check_message(traj, "trajectory_msgs/JointTrajectory")
    assert traj["joint_names"] == robot.joint_names and len(traj["points"]) == len(plan.trajectory)
    assert moveit["trajectory_grasp_index"] == plan.trajectory.grasp_index


def test_the_simulator_places_the_arm_and_reports_its_contacts():
    from graspxfer import sim

    if not sim.available():
        pytest.skip("graspxfer[sim] (MuJoCo) is not installed")
    from graspxfer.demo import demo_config, demo_database

    d = sim.make_demo(seed=0, n_per_category=1, view="full")
    cfg = demo_config(d.T_camera_table)
    planner = gx.Planner(demo_database(d.templates), Robot.fanuc_lr_mate_200id_7l(), cfg)
    obj = d.test_objects[0]
    plan = planner.plan(obj.cloud, obj.normals)
    T_table_camera = np.linalg.inv(obj.T_camera_table)
    T_wo, T_wg = T_table_camera @ obj.T_camera_object, T_table_camera @ plan.T_camera_grasp
    placed = []
    simulator = sim.Simulator(obj.mesh, cfg.gripper, sim.SimOptions(arm=True))
    r = simulator.run(
        T_wo,
        T_wg,
        plan.grasp.width,
        recorder=lambda phase, data: placed.append((phase, np.array(data.mocap_pos[simulator.arm.mocap[2]]))),
    )
    assert r.success and r.arm_contacts == [], (r.message, r.arm_contacts)
    # after the lift (and at the end: the hand is back at the top) link_3's body sits where FK of
    # the hand's IK puts it, the demo base 0.45 m behind the table origin
    link3 = next(i for i, (name, *_) in enumerate(simulator.arm.links) if name.endswith("link_3"))
    assert link3 == 2
    frames = Robot.fanuc_lr_mate_200id_7l().link_frames(simulator.arm.q)
    np.testing.assert_allclose(dict(placed)["lift"], (simulator.arm.T_world_base @ frames[3])[:3, 3], atol=1e-6)
    # the base under the part: link_1 and link_2 stand in it, reported from the first phase
    T_wb = np.eye(4)
    T_wb[:3, 3] = [T_wo[0, 3], T_wo[1, 3], -0.30]
    r = sim.simulate_grasp(
        obj.mesh, T_wo, T_wg, plan.grasp.width, cfg.gripper, sim.SimOptions(arm=True, T_world_base=T_wb)
    )
    assert ("settle", "link_1", "object") in r.arm_contacts
    # a base out of reach: the arm cannot follow, and says so; parked links touch nothing
    T_wb[:3, 3] = [3.0, 0.0, 0.0]
    r = sim.simulate_grasp(
        obj.mesh, T_wo, T_wg, plan.grasp.width, cfg.gripper, sim.SimOptions(arm=True, T_world_base=T_wb)
    )
    assert ("settle", "arm", "unreachable") in r.arm_contacts
    assert all(what == "unreachable" for _, _, what in r.arm_contacts)
    with pytest.raises(ValueError, match="arm_period"):
        sim.SimOptions(arm=True, arm_period=0.0).validate()


def test_the_gripper_keeps_clear_of_the_rest_of_the_scene():
    from graspxfer import sim
    from graspxfer.demo import demo_config, demo_database

    # A block of points where the +y finger would be: a hit on the scene, not on the object.
    g = gx.GripperModel()
    boxes = {b.part: b for b in g.boxes(0.04)}
    finger = boxes[gx.collision.GripperPart.FingerPositive].T_grasp_box[:3, 3]
    block = finger + np.random.default_rng(1).uniform(-0.004, 0.004, (50, 3))
    scene = gx.collision.CollisionScene(np.zeros((0, 3)), g, gx.collision.CollisionSceneOptions(), scene_points=block)
    r = scene.check(np.eye(4), 0.04)
    assert r.collides and {(h.part, h.obstacle) for h in r.hits} == {
        (gx.collision.GripperPart.FingerPositive, gx.collision.Obstacle.Scene)
    }
    assert np.isnan(scene.pad_span(np.eye(4), 0.04)).all()  # the rest of the scene is not the object
    # The planner: obstacle points where the naive grasp's fingers close move the grasp.
    d = sim.make_demo(seed=0, n_per_category=1, view="full")
    cfg = demo_config(d.T_camera_table)
    planner = gx.Planner(demo_database(d.templates), Robot.fanuc_lr_mate_200id_7l(), cfg)
    obj = next(o for o in d.test_objects if o.category == "cup")
    naive = planner.plan(obj.cloud, obj.normals)
    assert naive.ok()
    T = np.asarray(naive.T_camera_grasp)
    opening = cfg.gripper.opening(naive.grasp.width)
    outside = T[:3, 3] + T[:3, 1] * (0.5 * opening + 0.004) + T[:3, 2] * (cfg.gripper.finger_tip - 0.02)
    pts = outside + np.random.default_rng(2).uniform(-0.003, 0.003, (40, 3))
    moved = planner.plan(obj.cloud, obj.normals, obstacles=pts)
    check = gx.collision.CollisionScene(
        np.zeros((0, 3)), cfg.gripper, gx.collision.CollisionSceneOptions(), scene_points=pts
    )
    assert check.collides(T, naive.grasp.width)  # today's grasp runs a finger into the obstacle
    if moved.ok():
        assert not check.collides(np.asarray(moved.T_camera_grasp), moved.grasp.width)
        assert not np.allclose(moved.T_camera_grasp, T)
    # plan_scene passes the other objects (PlannerConfig.avoid_other_objects, on by default)
    assert gx.PlannerConfig().avoid_other_objects
