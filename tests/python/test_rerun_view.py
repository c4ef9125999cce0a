"""The 3-D view of a plan (issue 28): report.write_rerun writes a rerun .rrd recording, read back
here with rerun's own reader (rerun.chunk.RrdReader) and checked with numbers: the entity paths,
the point counts, one strip per candidate, the chosen gripper's boxes where GripperModel.boxes puts
them at the chosen pose, the flange axes, the colours; atomic replacement; bad arguments."""

from __future__ import annotations

import errno
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import Planner, Robot, demo, sim
from graspxfer import report as rp
from shapes import cup_scene_plan_argv

rr = pytest.importorskip("rerun", reason="rerun-sdk (the [viz] extra) not installed")

GREY = (150, 150, 150)


@pytest.fixture(scope="module")
def planned():
    """A planner on the one-object-per-category demo, a cup's GraspPlan and a two-object ScenePlan."""
    d = sim.make_demo(seed=0, n_per_category=1)
    planner = Planner(
        demo.demo_database(d.templates), Robot.fanuc_lr_mate_200id_7l(), demo.demo_config(d.T_camera_table)
    )
    cup = next(o for o in d.test_objects if o.category == "cup")
    plan = planner.plan(cup.cloud, cup.normals)
    assert plan.ok(), plan.message
    scene = sim.scene_cloud(["cup", "toy_humanoid"], seed=3)
    splan = planner.plan_scene(scene.cloud, scene.background)
    assert splan.ok(), splan.message
    return planner, cup.cloud, plan, scene.cloud, splan


def read(path: Path) -> dict:
    """entity path (without the leading /) -> {component column: its one static row, as Python}."""
    out = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        assert chunk.is_static and chunk.num_rows == 1, chunk.entity_path
        batch = chunk.to_record_batch()
        cols = {n.split(":", 1)[1]: batch.column(n)[0].as_py() for n in batch.schema.names if ":" in n}
        out.setdefault(chunk.entity_path.lstrip("/"), {}).update(cols)
    return out


def vec3(rows) -> np.ndarray:
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def rgb(packed: int) -> tuple[int, int, int]:
    return (packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255


def quat_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def moved(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ T[:3, :3].T + T[:3, 3]


def assert_gripper_at(ent: dict, gripper, T_frame_grasp: np.ndarray, width: float) -> None:
    boxes = gripper.boxes(width)
    assert [int(b.part) for b in boxes] == [0, 1, 2]  # palm, finger -y, finger +y
    poses = [T_frame_grasp @ np.asarray(b.T_grasp_box) for b in boxes]
    np.testing.assert_allclose(vec3(ent["centers"]), [P[:3, 3] for P in poses], atol=1e-6)
    np.testing.assert_allclose(vec3(ent["half_sizes"]), [np.asarray(b.size) / 2 for b in boxes], atol=1e-7)
    for q, P in zip(ent["quaternions"], poses):
        np.testing.assert_allclose(quat_matrix(q), P[:3, :3], atol=1e-6)


def assert_axes(ent: dict, T: np.ndarray) -> None:
    np.testing.assert_allclose(vec3(ent["origins"]), [T[:3, 3]] * 3, atol=1e-6)
    np.testing.assert_allclose(vec3(ent["vectors"]), 0.1 * T[:3, :3].T, atol=1e-6)  # x, y, z: 0.1 m each


def test_object_plan_in_the_base_frame(planned, tmp_path):
    planner, cloud, plan, _, _ = planned
    cfg = planner.config
    T_bc = np.asarray(cfg.T_base_camera)
    out = rp.write_rerun(tmp_path / "sub" / "cup.rrd", plan, object_cloud=cloud, config=cfg)
    assert out == tmp_path / "sub" / "cup.rrd" and out.stat().st_size > 1000
    e = read(out)
    n = len(plan.candidates)
    assert n == 4
    expected = {
        "plan",
        "objects/0/cloud",
        "objects/0/model",
        "grasp/gripper",
        "robot/base",
        "robot/flange",
        "camera",
    } | {f"objects/0/candidates/{i}" for i in range(n)}
    assert expected <= set(e) and "scene/points" not in e
    assert not any(p.startswith("objects/0/candidates/") for p in set(e) - expected)  # exactly n strips
    # the object cloud, every point, moved into the base frame (float32 in the file: 1e-6 m)
    np.testing.assert_allclose(vec3(e["objects/0/cloud"]["positions"]), moved(T_bc, cloud), atol=1e-6)
    assert e["objects/0/cloud"]["labels"] == ["0: cup"]
    model = np.asarray(plan.completion.points)
    assert len(vec3(e["objects/0/model"]["positions"])) == len(model) > len(cloud)
    # one strip of 7 points per candidate, through the fingertips at the candidate's pose
    gm = cfg.gripper
    for i, c in enumerate(plan.candidates):
        strips = e[f"objects/0/candidates/{i}"]["strips"]
        assert len(strips) == 1 and len(strips[0]) == 7
        T = T_bc @ np.asarray(c.grasp.pose)
        finger = next(b for b in gm.boxes(c.grasp.width) if int(b.part) == 1)
        tip_z = np.asarray(finger.T_grasp_box)[2, 3] + finger.size[2] / 2
        assert np.linalg.inv(T)[:3] @ np.r_[vec3(strips[0])[0], 1] == pytest.approx(
            [0, -gm.opening(c.grasp.width) / 2, tip_z], abs=1e-6
        )
    # colours: the rejected candidate grey, the best executable one green, the chosen one labelled
    colours = [rgb(e[f"objects/0/candidates/{i}"]["colors"][0]) for i in range(n)]
    rejected = [i for i, c in enumerate(plan.candidates) if c.rejection]
    assert rejected == [1] and colours[1] == GREY
    best = max((i for i in range(n) if i not in rejected), key=lambda i: plan.candidates[i].rank_score)
    assert colours[best] == (26, 152, 80)
    assert "chosen" in e[f"objects/0/candidates/{plan.chosen}"]["labels"][0]
    # the gripper at the chosen (refined) grasp, the flange where IK put it
    assert_gripper_at(e["grasp/gripper"], gm, np.asarray(plan.T_base_grasp), plan.grasp.width)
    assert_axes(e["robot/flange"], np.asarray(plan.T_base_flange))
    assert_axes(e["robot/base"], np.eye(4))
    assert_axes(e["camera"], T_bc)
    (text,) = e["plan"]["text"]
    assert text.startswith("# ok") and plan.grasp.name in text and "joints (rad)" in text


def test_scene_plan_and_the_camera_frame(planned, tmp_path):
    planner, _, _, scene, splan = planned
    cfg = planner.config
    e = read(rp.write_rerun(tmp_path / "scene.rrd", splan, scene_cloud=scene, config=cfg, frame="camera"))
    # the camera frame: the scene as it came, every point of it
    assert len(vec3(e["scene/points"]["positions"])) == len(scene) == 13855
    np.testing.assert_allclose(vec3(e["scene/points"]["positions"]), scene, atol=1e-6)
    segs = list(splan.segmentation.objects)
    assert len(segs) == 2
    for k, seg in enumerate(segs):
        np.testing.assert_allclose(vec3(e[f"objects/{k}/cloud"]["positions"]), np.asarray(seg.cloud), atol=1e-6)
    strips = sorted(p for p in e if "/candidates/" in p)
    by_object = {int(k): p for k, p in zip(splan.object_indices, splan.objects)}
    assert len(strips) == sum(len(p.candidates) for p in splan.objects) == 10
    for k, p in by_object.items():
        assert {f"objects/{k}/candidates/{i}" for i in range(len(p.candidates))} <= set(strips)
    # category colours differ; one "chosen" strip in the whole scene, on the chosen object
    cats = [rgb(e[f"objects/{k}/cloud"]["colors"][0]) for k in range(2)]
    assert cats[0] != cats[1]
    chosen = [p for p in strips if e[p]["labels"][0].endswith(", chosen")]
    k = int(splan.object_indices[splan.chosen_object])
    assert chosen == [f"objects/{k}/candidates/{splan.chosen().chosen}"]
    c = splan.chosen()
    assert_gripper_at(e["grasp/gripper"], cfg.gripper, np.asarray(c.T_camera_grasp), c.grasp.width)
    T_cb = np.linalg.inv(np.asarray(cfg.T_base_camera))
    assert_axes(e["robot/flange"], T_cb @ np.asarray(c.T_base_flange))
    assert_axes(e["camera"], np.eye(4))
    # the same scene in the base frame (the default with a config): moved by T_base_camera
    b = read(rp.write_rerun(tmp_path / "base.rrd", splan, scene_cloud=scene, config=cfg))
    np.testing.assert_allclose(
        vec3(b["scene/points"]["positions"]), moved(np.asarray(cfg.T_base_camera), scene), atol=1e-6
    )
    assert cats == [rgb(b[f"objects/{k}/cloud"]["colors"][0]) for k in range(2)]  # colours stay put


def test_nan_rows_are_left_out_and_no_config_draws_the_default_gripper(planned, tmp_path):
    planner, cloud, plan, _, _ = planned
    organised = np.vstack([cloud, np.full((25, 3), np.nan)])
    e = read(rp.write_rerun(tmp_path / "c.rrd", plan, scene_cloud=organised, object_cloud=organised))
    assert len(vec3(e["scene/points"]["positions"])) == len(vec3(e["objects/0/cloud"]["positions"])) == len(cloud)
    # no config: the camera frame and GripperModel(), which the demo config's gripper equals here
    assert_gripper_at(e["grasp/gripper"], graspxfer.GripperModel(), np.asarray(plan.T_camera_grasp), plan.grasp.width)
    assert "robot/base" in e and "robot/flange" in e  # from the plan's own T_base_grasp


def test_failed_plans_draw_what_there_is_and_no_gripper(planned, tmp_path):
    planner, cloud, _, scene, _ = planned
    few = planner.plan(cloud[:10], None)
    assert few.status == "too_few_points" and len(few.candidates) == 0
    e = read(rp.write_rerun(tmp_path / "few.rrd", few, object_cloud=cloud[:10], config=planner.config))
    assert len(vec3(e["objects/0/cloud"]["positions"])) == 10
    assert e["objects/0/cloud"]["labels"][0].endswith("(too_few_points)")
    assert not {"grasp/gripper", "robot/flange", "objects/0/model"} & set(e)
    assert not any("/candidates/" in p for p in e)
    assert_axes(e["robot/base"], np.eye(4))  # the config still places the robot
    assert e["plan"]["text"][0].startswith("# too_few_points")
    table = scene[scene[:, 2] > np.percentile(scene[:, 2], 60)]  # the far points: the table, no object
    empty = planner.plan_scene(table)
    assert empty.status == "no_object"
    e = read(rp.write_rerun(tmp_path / "empty.rrd", empty, scene_cloud=table, config=planner.config))
    assert len(vec3(e["scene/points"]["positions"])) == len(table)
    assert not any(p.startswith("objects/") for p in e) and "grasp/gripper" not in e


def test_two_recordings_do_not_mix_and_the_global_one_is_untouched(planned, tmp_path):
    planner, cloud, plan, scene, splan = planned
    a = rp.write_rerun(tmp_path / "a.rrd", plan, object_cloud=cloud, config=planner.config)
    b = rp.write_rerun(tmp_path / "b.rrd", splan, scene_cloud=scene, config=planner.config)
    ra, rb = (rr.chunk.RrdReader(p).recordings() for p in (a, b))
    assert len(ra) == len(rb) == 1 and ra[0].recording_id != rb[0].recording_id
    assert "scene/points" not in read(a) and "objects/1/cloud" in read(b)
    assert rr.get_global_data_recording() is None


def test_an_existing_file_is_either_old_or_new(planned, tmp_path, monkeypatch):
    planner, cloud, plan, scene, splan = planned
    path = rp.write_rerun(tmp_path / "p.rrd", plan, object_cloud=cloud, config=planner.config)
    old = path.read_bytes()
    from graspxfer import _files

    real_write = _files.os.write

    def full_disk(fd, data):
        real_write(fd, bytes(data[: len(data) // 2]))  # half of it lands in the temporary, then ENOSPC
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(_files.os, "write", full_disk)
    with pytest.raises(graspxfer.FileFormatError, match="No space left"):
        rp.write_rerun(path, splan, scene_cloud=scene, config=planner.config)
    monkeypatch.undo()
    assert path.read_bytes() == old and sorted(p.name for p in tmp_path.iterdir()) == ["p.rrd"]
    rp.write_rerun(path, splan, scene_cloud=scene, config=planner.config)
    assert path.read_bytes() != old and "scene/points" in read(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.rrd"]  # no temporary left beside it


def test_bad_arguments_name_what_is_wrong(planned, tmp_path):
    planner, cloud, plan, _, splan = planned
    cfg = planner.config
    with pytest.raises(TypeError, match="plan: expected a GraspPlan or a ScenePlan, got dict"):
        rp.write_rerun(tmp_path / "x.rrd", {"status": "ok"}, object_cloud=cloud)
    with pytest.raises(ValueError, match=r"path: expected a file name ending in \.rrd"):
        rp.write_rerun(tmp_path / "x.png", plan, object_cloud=cloud)
    with pytest.raises(TypeError, match="path: expected a file name"):
        rp.write_rerun(3, plan, object_cloud=cloud)
    (tmp_path / "folder.rrd").mkdir()
    with pytest.raises(graspxfer.FileFormatError, match="not a regular file"):
        rp.write_rerun(tmp_path / "folder.rrd", plan, object_cloud=cloud)
    (tmp_path / "afile").write_text("x")
    with pytest.raises(graspxfer.FileFormatError, match="cannot create its folder"):
        rp.write_rerun(tmp_path / "afile" / "p.rrd", plan, object_cloud=cloud)
    with pytest.raises(ValueError, match="object_cloud: needed"):
        rp.write_rerun(tmp_path / "x.rrd", plan, config=cfg)
    with pytest.raises(ValueError, match=r"object_cloud: expected shape \(N, 3\)"):
        rp.write_rerun(tmp_path / "x.rrd", plan, object_cloud=cloud[:, :2])
    with pytest.raises(ValueError, match=r"scene_cloud: expected shape \(N, 3\)"):
        rp.write_rerun(tmp_path / "x.rrd", splan, scene_cloud=np.zeros((4, 2)), config=cfg)
    with pytest.raises(ValueError, match="frame: expected 'base' or 'camera', got 'world'"):
        rp.write_rerun(tmp_path / "x.rrd", plan, object_cloud=cloud, config=cfg, frame="world")
    with pytest.raises(ValueError, match="config: frame='base' needs the PlannerConfig"):
        rp.write_rerun(tmp_path / "x.rrd", plan, object_cloud=cloud, frame="base")
    with pytest.raises(TypeError, match="config: expected None or a PlannerConfig, got dict"):
        rp.write_rerun(tmp_path / "x.rrd", plan, object_cloud=cloud, config={})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "folder.rrd"]  # nothing written


def test_without_rerun_the_error_names_the_extra(planned, tmp_path, hide_module):
    planner, cloud, plan, _, _ = planned
    hide_module("rerun")
    with pytest.raises(graspxfer.MissingDependencyError, match=r"pip install 'graspxfer\[viz\]'") as e:
        rp.write_rerun(tmp_path / "p.rrd", plan, object_cloud=cloud, config=planner.config)
    assert isinstance(e.value, graspxfer.Error) and isinstance(e.value, ImportError)
    assert not (tmp_path / "p.rrd").exists()


def test_the_report_package_imports_without_rerun():
    code = (
        "import sys; sys.modules['rerun'] = None\n"
        "import graspxfer.report as r\n"
        "assert callable(r.write_rerun) and 'rerun' not in [m for m in sys.modules if sys.modules[m]]\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_score_colours_run_from_red_through_yellow_to_green():
    from graspxfer.report.rerun_view import score_colour

    assert score_colour(0.0) == (215, 48, 39)
    assert score_colour(0.5) == (254, 224, 139)
    assert score_colour(1.0) == (26, 152, 80)
    assert score_colour(-3) == score_colour(0.0) and score_colour(7) == score_colour(1.0)


def test_cli_plan_writes_the_recording_beside_the_json(planned, tmp_path):
    from graspxfer.cli import main as cli_main

    planner, _, _, _, _ = planned
    d = sim.make_demo(seed=0, n_per_category=1)
    scene, argv = cup_scene_plan_argv(tmp_path, d.templates, planner.config)
    rc = cli_main(argv + ["--rerun", str(tmp_path / "plan.rrd")])
    assert rc == 0
    rec = read(tmp_path / "plan.rrd")
    assert len(vec3(rec["scene/points"]["positions"])) == np.isfinite(scene.cloud).all(axis=1).sum()
    assert "grasp/gripper" in rec
