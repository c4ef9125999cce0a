"""Gripper presets and box models from a gripper URDF (issue 28, "the cell's gripper"): the presets'
numbers against their cited sources, from_urdf's boxes against URDFs whose answer the test knows
(primitives exactly, an STL finger to 1e-9), hostile and malformed URDFs refused, a plan with the
Robotiq preset, and the docs' snippet run as written."""

from __future__ import annotations

import math
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import ConfigError, FileFormatError, PlannerConfig, grippers

ROOT = Path(__file__).resolve().parents[2]


def rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


# --- presets ---------------------------------------------------------------------------------------


def test_robotiq_preset_numbers_match_their_sources():
    p = grippers.preset("robotiq_2f_85")
    g = p.gripper
    assert g.max_opening == pytest.approx(0.085)  # Robotiq's stroke
    assert g.finger_width == pytest.approx(0.022)  # the URDF's pad box, 22 mm
    assert g.finger_tip == pytest.approx(0.0375 / 2)  # half the 37.5 mm pad beyond its centre
    # TCP: the 11 mm coupling plus the pad centre 0.130324 m above the base link (the pad chain of
    # robotiq_arg2f_85_model_macro.xacro; GraspGen's depth)
    z_pad = 0.054904 - 0.0041 + 0.0471 + 0.03242
    assert z_pad == pytest.approx(0.130324, abs=1e-9)
    want = np.eye(4)
    want[2, 3] = 0.011 + z_pad
    np.testing.assert_allclose(p.T_flange_grasp, want, atol=1e-12)
    np.testing.assert_allclose(p.T_mount_grasp()[:3, 3], [0, 0, z_pad], atol=1e-12)
    # the fingers reach from the palm face (highest pivot 0.06142 + 9 mm linkage radius) to the tip
    assert g.finger_length == pytest.approx(z_pad + 0.01875 - (0.06142 + 0.009))
    assert g.finger_thickness == pytest.approx(0.0306011 + 0.0315 + 0.0061 + 0.009 - 0.0425)
    np.testing.assert_allclose(g.palm_size, [0.08, 2 * (0.0682011 + 0.009), 0.011 + 0.07042], atol=1e-12)
    # the palm's back face is the flange
    assert g.finger_tip - g.finger_length - g.palm_size[2] == pytest.approx(-p.T_flange_grasp[2, 3])
    assert p.opening_range == (0.0, 0.085) and p.sources


def test_franka_preset_numbers_match_their_sources():
    p = grippers.preset("franka_hand")
    g = p.gripper
    assert g.max_opening == pytest.approx(0.08)  # 2 x the 0.04 m finger joint limit
    assert p.T_mount_grasp()[2, 3] == pytest.approx(0.1034)  # hand_tcp
    np.testing.assert_allclose(p.T_flange_grasp[:3, :3], rpy(0, 0, -math.pi / 4), atol=1e-12)
    assert g.finger_tip == pytest.approx(0.0584 + 0.04525 + 0.00925 - 0.1034)  # rubber tip's top
    assert g.finger_length == pytest.approx(0.04525 + 0.00925)
    assert g.finger_width == pytest.approx(0.022)
    assert g.finger_thickness == pytest.approx(0.0185 + 0.0075 + 0.00002)  # screw mount's outer face
    np.testing.assert_allclose(g.palm_size, [0.08, 0.18, 0.0584], atol=1e-12)
    assert g.finger_tip - g.finger_length - g.palm_size[2] == pytest.approx(-0.1034)


def test_presets_apply_copies_and_unknown_names():
    assert set(grippers.PRESETS) >= {"robotiq_2f_85", "franka_hand"}
    a = grippers.preset("robotiq_2f_85")
    a.gripper.max_opening = 0.05
    assert grippers.preset("robotiq_2f_85").gripper.max_opening == pytest.approx(0.085)  # a fresh copy each time
    cfg = grippers.apply_preset(PlannerConfig(), "franka_hand")
    assert cfg.gripper.max_opening == pytest.approx(0.08) and cfg.T_flange_grasp[2, 3] == pytest.approx(0.1034)
    cfg.gripper.finger_tip = 0.0
    assert grippers.preset("franka_hand").gripper.finger_tip == pytest.approx(0.0095)
    # the cell's own mounting: the Robotiq straight on the flange
    cfg = grippers.preset("robotiq_2f_85").apply(None, T_flange_mount=np.eye(4))
    assert cfg.T_flange_grasp[2, 3] == pytest.approx(0.130324)
    with pytest.raises(ConfigError, match="franka_hand, robotiq_2f_85"):
        grippers.preset("robotiq_2f_140")
    with pytest.raises(ConfigError, match="4x4"):
        grippers.preset("franka_hand").apply(None, T_flange_mount=np.eye(3))
    with pytest.raises(ValueError):  # the preset's arrays are read-only
        grippers.preset("franka_hand").T_flange_grasp[0, 0] = 2.0


# --- from_urdf: a box gripper whose answer the test knows ----------------------------------------

BOX_URDF = """<?xml version="1.0"?>
<robot name="box_gripper">
  <link name="palm">
    <collision><origin xyz="0 0 0.02"/><geometry><box size="0.06 0.10 0.04"/></geometry></collision>
    <collision><origin xyz="0 0 0.02" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.01" length="0.12"/></geometry></collision>
  </link>
  <link name="left">{left}</link>
  <link name="right">{right}</link>
  <link name="tcp"/>
  <joint name="left_joint" type="prismatic">
    <parent link="palm"/><child link="left"/><origin xyz="0 0 0.04"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.03" effort="1" velocity="1"/>
  </joint>
  <joint name="right_joint" type="prismatic">
    <parent link="palm"/><child link="right"/><origin xyz="0 0 0.04" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.03" effort="1" velocity="1"/><mimic joint="left_joint"/>
  </joint>
  <joint name="tcp_joint" type="fixed"><parent link="palm"/><child link="tcp"/><origin xyz="0 0 0.08"/></joint>
</robot>
"""
BOX_FINGER = '<collision><origin xyz="0 0.005 0.025"/><geometry><box size="0.02 0.01 0.05"/></geometry></collision>'


def write(tmp_path, text, name="gripper.urdf"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_from_urdf_box_primitives_exactly(tmp_path):
    path = write(tmp_path, BOX_URDF.format(left=BOX_FINGER, right=BOX_FINGER))
    p = grippers.from_urdf(path, palm_link="palm", finger_links=("left", "right"), tcp_link="tcp")
    g = p.gripper
    assert p.name == "box_gripper" and p.finger_joints == ("left_joint",)
    for got, want in [
        (g.max_opening, 0.06),
        (g.finger_width, 0.02),
        (g.finger_thickness, 0.01),
        (g.finger_length, 0.05),
        (g.finger_tip, 0.01),
    ]:
        assert got == pytest.approx(want, abs=1e-12)
    np.testing.assert_allclose(g.palm_size, [0.06, 0.12, 0.04], atol=1e-12)  # y from the cylinder
    np.testing.assert_allclose(p.T_flange_grasp[:3, 3], [0, 0, 0.08], atol=1e-12)
    assert p.opening_range == pytest.approx((0.0, 0.06), abs=1e-12)
    # without the TCP link: between the fingers, tip_depth behind the tips: the same frame here
    q = grippers.from_urdf(path, palm_link="palm", finger_links=("left", "right"), tip_depth=0.01)
    np.testing.assert_allclose(q.T_flange_grasp[:3, 3], [0, 0, 0.08], atol=1e-12)
    assert q.gripper.finger_tip == pytest.approx(0.01, abs=1e-12)
    # the model plans as the planner's own
    cfg = p.apply(PlannerConfig())
    assert cfg.gripper.max_opening == pytest.approx(0.06) and cfg.T_flange_grasp[2, 3] == pytest.approx(0.08)


def test_from_urdf_franka_boxes_give_the_preset_fingers(tmp_path):
    """The Franka Hand's cited finger boxes, as a URDF: from_urdf's fingers are the preset's."""
    boxes = "".join(
        f'<collision><origin xyz="0 {y} {z}" rpy="{r} 0 0"/><geometry><box size="{sx} {sy} {sz}"/>'
        f"</geometry></collision>"
        for (_, y, z), (sx, sy, sz), r in grippers._FR_FINGER_BOXES
    )
    text = f"""<robot name="hand"><link name="hand"><collision><origin xyz="0 0 0.0292"/>
      <geometry><box size="0.08 0.18 0.0584"/></geometry></collision></link>
      <link name="leftfinger">{boxes}</link><link name="rightfinger">{boxes}</link><link name="hand_tcp"/>
      <joint name="finger_joint1" type="prismatic"><parent link="hand"/><child link="leftfinger"/>
        <origin xyz="0 0 0.0584"/><axis xyz="0 1 0"/><limit lower="0.0" upper="0.04" effort="100" velocity="0.2"/></joint>
      <joint name="finger_joint2" type="prismatic"><parent link="hand"/><child link="rightfinger"/>
        <origin xyz="0 0 0.0584" rpy="0 0 3.141592653589793"/><axis xyz="0 1 0"/>
        <limit lower="0.0" upper="0.04" effort="100" velocity="0.2"/><mimic joint="finger_joint1"/></joint>
      <joint name="hand_tcp_joint" type="fixed"><parent link="hand"/><child link="hand_tcp"/>
        <origin xyz="0 0 0.1034"/></joint></robot>"""
    u = grippers.from_urdf(
        write(tmp_path, text), palm_link="hand", finger_links=("leftfinger", "rightfinger"), tcp_link="hand_tcp"
    ).gripper
    f = grippers.preset("franka_hand").gripper
    assert u.max_opening == pytest.approx(0.08 - 2 * 0.00002, abs=1e-12)  # the rubber tips' inner faces
    for k in ("finger_width", "finger_thickness", "finger_length", "finger_tip"):
        assert getattr(u, k) == pytest.approx(getattr(f, k), abs=1e-9), k
    np.testing.assert_allclose(u.palm_size, f.palm_size, atol=1e-12)


def robotiq_chain_urdf():
    """The four-bar finger chain of ros-industrial-attic/robotiq robotiq_arg2f_85_model_macro.xacro
    (joint origins as there), with the pad boxes as the only finger geometry."""

    def side(s, origin, rpy_z, mimic):
        lim = '<limit lower="0" upper="0.8" effort="1" velocity="1"/>'
        return f"""<link name="{s}_outer_knuckle"/><link name="{s}_outer_finger"/><link name="{s}_inner_finger"/>
          <link name="{s}_pad"><collision><geometry><box size="0.022 0.00635 0.0375"/></geometry></collision></link>
          <joint name="{s}_knuckle_joint" type="revolute"><parent link="base"/><child link="{s}_outer_knuckle"/>
            <origin xyz="{origin}" rpy="0 0 {rpy_z}"/><axis xyz="1 0 0"/>{lim}{mimic}</joint>
          <joint name="{s}_outer_finger_joint" type="fixed"><parent link="{s}_outer_knuckle"/>
            <child link="{s}_outer_finger"/><origin xyz="0 0.0315 -0.0041"/></joint>
          <joint name="{s}_inner_finger_joint" type="revolute"><parent link="{s}_outer_finger"/>
            <child link="{s}_inner_finger"/><origin xyz="0 0.0061 0.0471"/><axis xyz="1 0 0"/>
            <limit lower="-0.8757" upper="0.8757" effort="1" velocity="1"/>
            <mimic joint="left_knuckle_joint" multiplier="-1"/></joint>
          <joint name="{s}_pad_joint" type="fixed"><parent link="{s}_inner_finger"/><child link="{s}_pad"/>
            <origin xyz="0 -0.0220203446692936 0.03242"/></joint>"""

    return (
        """<robot name="rq"><link name="base"><collision><origin xyz="0 0 0.03"/><geometry>
        <box size="0.08 0.12 0.06"/></geometry></collision></link>"""
        + side("left", "0 -0.0306011 0.054904", math.pi, "")
        + side("right", "0 0.0306011 0.054904", 0, '<mimic joint="left_knuckle_joint"/>')
        + "</robot>"
    )


def test_from_urdf_revolute_four_bar_opens_at_its_limit(tmp_path):
    p = grippers.from_urdf(
        write(tmp_path, robotiq_chain_urdf()),
        palm_link="base",
        finger_links=("left_pad", "right_pad"),
        tip_depth=0.01875,
    )
    g = p.gripper
    assert p.finger_joints == ("left_knuckle_joint",)
    y_pad = 0.0306011 + 0.0315 + 0.0061 - 0.0220203446692936
    assert g.max_opening == pytest.approx(2 * (y_pad - 0.00635 / 2), abs=1e-9)  # 86.0 mm, fully open at 0
    np.testing.assert_allclose(p.T_flange_grasp[:3, 3], [0, 0, 0.130324], atol=1e-9)  # the pad centre
    for got, want in [
        (g.finger_tip, 0.01875),
        (g.finger_width, 0.022),
        (g.finger_thickness, 0.00635),
        (g.finger_length, 0.149074 - 0.06),
    ]:
        assert got == pytest.approx(want, abs=1e-9)
    assert 0 <= p.opening_range[0] < 0.02  # closed at the 0.8 rad limit


def write_stl(path, triangles):
    t = np.asarray(triangles, np.float32)
    blob = b"\0" * 80 + struct.pack("<I", len(t))
    for tri in t:
        blob += np.zeros(3, np.float32).tobytes() + tri.tobytes() + b"\0\0"
    path.write_bytes(blob)
    return np.unique(t.reshape(-1, 3), axis=0).astype(float)


def test_from_urdf_stl_finger_bounds(tmp_path):
    pkg = tmp_path / "my_gripper"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "urdf").mkdir()
    rng = np.random.default_rng(3)
    tris = rng.uniform([-11, 0, 0], [11, 12, 55], size=(20, 3, 3))  # mm
    v = write_stl(pkg / "meshes" / "finger.stl", tris)
    geo_rpy, geo_xyz = (0.1, -0.2, 0.3), np.array([0.001, 0.004, 0.003])
    mesh = (
        f'<collision><origin xyz="{" ".join(map(str, geo_xyz))}" rpy="{" ".join(map(str, geo_rpy))}"/>'
        '<geometry><mesh filename="{f}" scale="0.001 0.001 0.001"/></geometry></collision>'
    )
    text = BOX_URDF.format(
        left=mesh.format(f="package://my_gripper/meshes/finger.stl"), right=mesh.format(f="../meshes/finger.stl")
    )
    # ../meshes from the urdf folder leaves it: the package's own folder is given as the root
    path = write(pkg / "urdf", text)
    with pytest.raises(FileFormatError, match="outside"):
        grippers.from_urdf(path, palm_link="palm", finger_links=("left", "right"), tcp_link="tcp")
    path = write(pkg, text.replace("../meshes", "meshes"))
    p = grippers.from_urdf(path, palm_link="palm", finger_links=("left", "right"), tcp_link="tcp")
    # the expected bounds, by hand: finger frame at the open 0.03 m, then the mesh's origin
    pts = (v * 0.001) @ rpy(*geo_rpy).T + geo_xyz
    left = pts + [0, 0.03, 0.04 - 0.08]
    right = pts @ rpy(0, 0, math.pi).T + rpy(0, 0, math.pi) @ [0, 0.03, 0] + [0, 0, 0.04 - 0.08]
    g = p.gripper
    opening = left[:, 1].min() - right[:, 1].max()
    assert g.max_opening == pytest.approx(opening, abs=1e-9)
    assert g.finger_thickness == pytest.approx(max(left[:, 1].max(), -right[:, 1].min()) - opening / 2, abs=1e-9)
    assert g.finger_width == pytest.approx(2 * np.abs(np.r_[left[:, 0], right[:, 0]]).max(), abs=1e-9)
    assert g.finger_tip == pytest.approx(max(left[:, 2].max(), right[:, 2].max()), abs=1e-9)
    assert g.finger_length == pytest.approx(g.finger_tip - (0.04 - 0.08), abs=1e-9)


# --- hostile and malformed URDFs --------------------------------------------------------------------


def finger_args():
    return {"palm_link": "palm", "finger_links": ("left", "right"), "tcp_link": "tcp"}


OK = BOX_URDF.format(left=BOX_FINGER, right=BOX_FINGER)
BAD = [
    (
        "billion_laughs",
        '<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;">]>'
        "<robot name='x'><link name='palm'>&lol2;</link></robot>",
        "DOCTYPE",
    ),
    ("not_xml", "<robot><link name='palm'>", "well-formed"),
    ("missing_link", OK.replace('<link name="right">', '<link name="rite">'), "link 'right', which is missing"),
    (
        "no_limit",
        OK.replace('<limit lower="0" upper="0.03" effort="1" velocity="1"/>\n  </joint>', "</joint>", 1),
        "without <limit>",
    ),
    ("nan", OK.replace('xyz="0 0 0.08"', 'xyz="0 nan 0.08"'), "finite"),
    (
        "cycle",
        OK.replace(
            '<joint name="tcp_joint" type="fixed"><parent link="palm"/><child link="tcp"/>',
            '<joint name="back" type="fixed"><parent link="left"/><child link="palm"/></joint>'
            '<joint name="tcp_joint" type="fixed"><parent link="palm"/><child link="tcp"/>',
        ),
        "cycle",
    ),
    ("two_parents", OK.replace('<child link="tcp"/>', '<child link="left"/>'), "child of joints"),
    (
        "mesh_outside",
        OK.replace(BOX_FINGER, '<collision><geometry><mesh filename="/etc/passwd.stl"/></geometry></collision>', 1),
        "outside",
    ),
    ("bad_geometry", OK.replace('box size="0.02 0.01 0.05"', 'box size="0.02 -0.01 0.05"', 1), "positive"),
]


@pytest.mark.parametrize("name, text, message", BAD, ids=[b[0] for b in BAD])
def test_malformed_urdfs_raise_file_format_errors(tmp_path, name, text, message):
    with pytest.raises(FileFormatError, match=re.escape(message)):
        grippers.from_urdf(write(tmp_path, text), **finger_args())


def test_huge_and_special_files_are_refused(tmp_path):
    huge = tmp_path / "huge.urdf"
    with open(huge, "wb") as f:
        f.truncate(9 << 20)  # sparse: refused by its size before a byte is read
    with pytest.raises(FileFormatError, match="at most"):
        grippers.from_urdf(huge, **finger_args())
    with pytest.raises(FileFormatError, match="not a regular file"):
        grippers.from_urdf(tmp_path, **finger_args())
    with pytest.raises(FileFormatError, match="tcp link 'nope' is missing"):
        grippers.from_urdf(write(tmp_path, OK), palm_link="palm", finger_links=("left", "right"), tcp_link="nope")
    with pytest.raises(FileFormatError, match="no <collision> geometry"):
        grippers.from_urdf(write(tmp_path, OK), palm_link="tcp", finger_links=("left", "right"))
    with pytest.raises(FileFormatError, match="two fingers"):
        grippers.from_urdf(write(tmp_path, OK), palm_link="palm", finger_links=("left",))
    # a TCP beyond the fingertips fails the model's own check, as a FileFormatError naming the file
    with pytest.raises(FileFormatError, match="beyond the fingertips"):
        grippers.from_urdf(write(tmp_path, OK.replace('xyz="0 0 0.08"', 'xyz="0 0 0.2"')), **finger_args())


# --- planning with the preset -----------------------------------------------------------------------


def test_robotiq_preset_plans_a_demo_object():
    from graspxfer import Planner, Robot, demo, sim

    d = sim.make_demo(seed=0, n_per_category=1)
    preset = grippers.preset("robotiq_2f_85")
    cfg = preset.apply(demo.demo_config(d.T_camera_table))
    planner = Planner(demo.demo_database(d.templates), Robot.fanuc_lr_mate_200id_7l(), cfg)
    cup = next(o for o in d.test_objects if o.category == "cup")
    plan = planner.plan(cup.cloud, cup.normals)
    assert plan.ok(), plan.message
    np.testing.assert_allclose(plan.T_base_grasp, plan.T_base_flange @ preset.T_flange_grasp, atol=1e-6)
    boxes = planner.config.gripper.boxes(plan.grasp.width)
    g = preset.gripper
    palm = [b for b in boxes if b.part == graspxfer.collision.GripperPart.Palm]
    fingers = [b for b in boxes if b.part != graspxfer.collision.GripperPart.Palm]
    assert len(palm) == 1 and len(fingers) == 2
    np.testing.assert_allclose(palm[0].size, g.palm_size, atol=1e-12)
    for b in fingers:
        np.testing.assert_allclose(b.size, [g.finger_width, g.finger_thickness, g.finger_length], atol=1e-12)
    # the chosen grasp is free with the preset's boxes, table included
    opts = graspxfer.collision.CollisionSceneOptions(table_plane=cfg.table_plane)
    scene = graspxfer.collision.CollisionScene(np.ascontiguousarray(cup.cloud), g, opts)
    assert not scene.collides(plan.T_camera_grasp, plan.grasp.width)


# --- docs --------------------------------------------------------------------------------------------


def test_the_grippers_section_of_docs_cell_md_runs(tmp_path):
    text = (ROOT / "docs" / "cell.md").read_text()
    section = text[text.index("## Grippers") :]
    section = section[: section.find("\n## ", 1)] if "\n## " in section[1:] else section
    blocks = re.findall(r"^```python\n(.*?)^```", section, re.MULTILINE | re.DOTALL)
    assert blocks, "docs/cell.md's Grippers section has no python block"
    for code in blocks:
        r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr[-3000:]


def test_cli_gripper_flag_applies_the_preset_and_names_bad_ones(tmp_path, capsys):
    import json

    from graspxfer import demo, io, sim
    from graspxfer.cli import main as cli_main

    d = sim.make_demo(seed=0, n_per_category=1)
    db_dir = tmp_path / "templates"
    demo.demo_database(d.templates).save(str(db_dir))
    cup = next(o for o in d.test_objects if o.category == "cup")
    io.write_cloud(str(tmp_path / "cup.pcd"), cup.cloud)
    demo.demo_config(d.T_camera_table).save(str(tmp_path / "cell.yaml"))
    base = [
        "plan",
        "--object",
        "--scene",
        str(tmp_path / "cup.pcd"),
        "--templates",
        str(db_dir),
        "--config",
        str(tmp_path / "cell.yaml"),
    ]
    assert cli_main([*base, "--gripper", "robotiq_2f_85", "--out", str(tmp_path / "plan.json")]) == 0
    plan = json.loads((tmp_path / "plan.json").read_text())
    # The chosen flange pose sits T_flange_grasp behind the grasp: the preset's, not the default's.
    T_fg = grippers.preset("robotiq_2f_85").T_flange_grasp
    T_bf = np.asarray(plan["chosen"]["T_base_flange"])
    T_bg = np.asarray(plan["chosen"]["T_base_grasp"])
    np.testing.assert_allclose(T_bf @ T_fg, T_bg, atol=1e-6)
    capsys.readouterr()
    assert cli_main([*base, "--gripper", "no_such_hand"]) == 2
    assert "robotiq_2f_85" in capsys.readouterr().err
    assert cli_main([*base, "--gripper", str(tmp_path / "hand.urdf")]) == 2
    assert "--gripper-links" in capsys.readouterr().err
    assert (
        cli_main(["demo", "--objects-per-category", "0", "--gripper", "no_such_hand", "--out", str(tmp_path / "demo")])
        == 2
    )
