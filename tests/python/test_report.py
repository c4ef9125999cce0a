"""Report layer: gripper geometry against a known pose, PNG files (signature, pixel size, not
blank), confusion percentages, timings, scenes, markdown/HTML pages, bad input."""

from __future__ import annotations

import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import report as rp
from shapes import rot

pytest.importorskip("matplotlib", reason="matplotlib (report pictures, the [report] extra) not installed")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def pose(R: np.ndarray, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def read_png(path: Path) -> np.ndarray:
    """Checks the signature and IHDR, then decodes with matplotlib; (H, W, channels) floats."""
    import matplotlib.image as mpimg

    data = Path(path).read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    img = mpimg.imread(path)
    assert img.shape[:2] == (height, width)
    return img


def assert_picture(path: Path, size_px: tuple[int, int]) -> np.ndarray:
    assert path.is_file()
    img = read_png(path)
    assert (img.shape[1], img.shape[0]) == size_px
    # Not blank: a white page with a few lines has almost no variance, a plot has plenty.
    grey = img[..., :3].mean(axis=2)
    assert grey.std() > 0.05
    assert (grey < 0.5).mean() > 0.002
    return img


def blob(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(0, 0.1, n)
    return np.c_[0.04 * np.cos(a), 0.04 * np.sin(a), z]


# ----------------------------------------------------------------------------------------------
# Gripper wireframe


def test_wireframe_in_its_own_frame():
    w, fl, fd, pd = 0.06, 0.05, 0.02, 0.03
    segs = rp.gripper_wireframe(np.eye(4), w, fl, fd, pd)
    assert len(segs) == 6 and all(s.shape == (2, 3) for s in segs)
    finger_neg, finger_pos, palm, stem, pad_neg, pad_pos = segs
    np.testing.assert_allclose(finger_neg, [[0, -w / 2, fd], [0, -w / 2, fd - fl]])
    np.testing.assert_allclose(finger_pos, [[0, w / 2, fd], [0, w / 2, fd - fl]])
    np.testing.assert_allclose(palm, [[0, -w / 2, fd - fl], [0, w / 2, fd - fl]])
    np.testing.assert_allclose(stem, [[0, 0, fd - fl], [0, 0, fd - fl - pd]])
    np.testing.assert_allclose(pad_neg.mean(axis=0), [0, -w / 2, 0])
    np.testing.assert_allclose(pad_pos.mean(axis=0), [0, w / 2, 0])
    assert np.linalg.norm(pad_pos[1] - pad_pos[0]) == pytest.approx(fd)
    np.testing.assert_allclose(pad_pos[1] - pad_pos[0], [fd, 0, 0])  # the pad spans x


def test_wireframe_follows_a_known_pose():
    R, t, w = rot(0.3, -0.7, 2.1), np.array([0.4, -0.2, 0.65]), 0.042
    segs = rp.gripper_wireframe(pose(R, t), w)
    x, y, z = R[:, 0], R[:, 1], R[:, 2]
    finger_neg, finger_pos, palm, stem, pad_neg, pad_pos = segs
    # Pads at +-width/2 along the grasp y from the origin, on the origin plane.
    np.testing.assert_allclose(pad_pos.mean(axis=0), t + w / 2 * y, atol=1e-12)
    np.testing.assert_allclose(pad_neg.mean(axis=0), t - w / 2 * y, atol=1e-12)
    assert np.linalg.norm(pad_pos.mean(axis=0) - pad_neg.mean(axis=0)) == pytest.approx(w)
    # Fingers parallel to z through the pads, tips ahead by finger_depth, bases behind.
    for seg, side in ((finger_neg, -1), (finger_pos, 1)):
        tip, base = seg
        np.testing.assert_allclose(tip, t + side * w / 2 * y + 0.02 * z, atol=1e-12)
        np.testing.assert_allclose(base, t + side * w / 2 * y - 0.03 * z, atol=1e-12)
        assert abs((base - tip) @ x) < 1e-12 and (base - tip) @ z == pytest.approx(-0.05)
    # The palm is behind the pads along -z, the stem further behind, both centred on the axis.
    palm_mid = palm.mean(axis=0)
    np.testing.assert_allclose(palm_mid, t - 0.03 * z, atol=1e-12)
    assert (palm_mid - t) @ z < 0
    np.testing.assert_allclose(stem[0], palm_mid, atol=1e-12)
    np.testing.assert_allclose(stem[1], t - 0.06 * z, atol=1e-12)
    np.testing.assert_allclose(palm[1] - palm[0], w * y, atol=1e-12)


def test_wireframe_rejects_bad_input():
    with pytest.raises(ValueError, match="T_frame_grasp"):
        rp.gripper_wireframe(np.eye(3), 0.04)
    with pytest.raises(ValueError, match="T_frame_grasp"):
        rp.gripper_wireframe(np.diag([1.0, 1.0, -1.0, 1.0]), 0.04)
    with pytest.raises(ValueError, match="width"):
        rp.gripper_wireframe(np.eye(4), -0.01)
    with pytest.raises(ValueError, match="width"):
        rp.gripper_wireframe(np.eye(4), float("nan"))
    with pytest.raises(ValueError, match="finger_depth"):
        rp.gripper_wireframe(np.eye(4), 0.04, finger_length=0.02, finger_depth=0.03)
    with pytest.raises(ValueError, match="finger_length"):
        rp.gripper_wireframe(np.eye(4), 0.04, finger_length=0.0)


# ----------------------------------------------------------------------------------------------
# Objects with grasps


def cup_grasps() -> list:
    side = pose(rot(0, np.pi / 2, 0) @ rot(0, 0, np.pi / 2), [-0.06, 0, 0.05])
    top = pose(rot(np.pi, 0, 0), [0.0, 0.04, 0.12])
    return [(side, 0.02, "handle", 0.8), (top, 0.015, "rim", 0.3), (np.eye(4), 0.03, "", "tab:red")]


def test_plot_object_grasps_writes_a_png_of_the_expected_size(tmp_path):
    out = rp.plot_object_grasps(tmp_path / "sub" / "cup.png", blob(1500), cup_grasps(), title="cup", highlight=0)
    assert out == tmp_path / "sub" / "cup.png"
    # 2 views x 4 in + 1.1 in colour bar, 4 in high, at 150 dpi.
    assert_picture(out, (round(9.1 * 150), 600))


def test_plot_object_grasps_without_scores_is_1200_by_600(tmp_path):
    grasps = [(T, w, lab, "tab:blue") for T, w, lab, _ in cup_grasps()]
    out = rp.plot_object_grasps(tmp_path / "c.png", blob(500), grasps)
    assert_picture(out, (1200, 600))
    out = rp.plot_object_grasps(
        tmp_path / "d.png", blob(500), [], views=("iso", "top", "side"), dpi=100, figsize=(9, 3)
    )
    assert_picture(out, (900, 300))


def test_plot_object_grasps_is_deterministic(tmp_path):
    a = rp.plot_object_grasps(tmp_path / "a.png", blob(800), cup_grasps(), highlight=1, dpi=60)
    b = rp.plot_object_grasps(tmp_path / "b.png", blob(800), cup_grasps(), highlight=1, dpi=60)
    assert a.read_bytes() == b.read_bytes()


def test_highlight_and_scores_change_the_picture(tmp_path):
    plain = read_png(rp.plot_object_grasps(tmp_path / "a.png", blob(800), cup_grasps(), dpi=80))
    chosen = read_png(rp.plot_object_grasps(tmp_path / "b.png", blob(800), cup_grasps(), highlight=0, dpi=80))
    # The chosen gripper gets a black outline: more dark pixels than without a highlight.
    dark = lambda img: (img[..., :3].mean(axis=2) < 0.15).sum()  # noqa: E731
    assert dark(chosen) > dark(plain) + 200


def test_plot_object_grasps_with_a_plot_frame_matches_a_transformed_input(tmp_path):
    T = pose(rot(0.2, 0.1, 0.5), [0.1, 0.2, 0.3])
    cloud = blob(600)
    grasps = cup_grasps()
    a = rp.plot_object_grasps(tmp_path / "a.png", cloud, grasps, T_plot_data=T, dpi=80)
    moved = [(T @ g[0], g[1], g[2], g[3]) for g in grasps]
    b = rp.plot_object_grasps(tmp_path / "b.png", cloud @ T[:3, :3].T + T[:3, 3], moved, dpi=80)
    diff = np.abs(read_png(a)[..., :3] - read_png(b)[..., :3])
    assert (diff > 0.2).mean() < 1e-3  # identical up to rounding of the transform


def test_plot_object_grasps_rejects_bad_input(tmp_path):
    g = cup_grasps()
    with pytest.raises(ValueError, match="cloud"):
        rp.plot_object_grasps(tmp_path / "a.png", np.zeros((5, 2)), g)
    with pytest.raises(ValueError, match="cloud"):
        rp.plot_object_grasps(tmp_path / "a.png", np.zeros((0, 3)), g)
    with pytest.raises(ValueError, match=r"grasps\[1\]"):
        rp.plot_object_grasps(tmp_path / "a.png", blob(10), [g[0], (np.eye(4), 0.02)])
    with pytest.raises(ValueError, match=r"grasps\[0\] T"):
        rp.plot_object_grasps(tmp_path / "a.png", blob(10), [(np.zeros((4, 4)), 0.02, "a", 1.0)])
    with pytest.raises(ValueError, match=r"grasps\[0\]"):
        rp.plot_object_grasps(tmp_path / "a.png", blob(10), [(np.eye(4), 0.02, "a", "nocolour")])
    with pytest.raises(ValueError, match="highlight"):
        rp.plot_object_grasps(tmp_path / "a.png", blob(10), g, highlight=3)
    with pytest.raises(ValueError, match="views"):
        rp.plot_object_grasps(tmp_path / "a.png", blob(10), g, views=("iso", "bottom"))
    with pytest.raises(ValueError, match="path"):
        rp.plot_object_grasps(tmp_path / "a.jpg", blob(10), g)
    with pytest.raises(ValueError, match="score_range"):
        rp.plot_object_grasps(tmp_path / "a.png", blob(10), g, score_range=(1.0, 0.0))
    assert not list(tmp_path.iterdir())


# ----------------------------------------------------------------------------------------------
# Confusion matrix


def parse_percent(cell: str) -> float:
    m = re.fullmatch(r"(\d+)\n(\d+\.\d)%", cell)
    return float(m.group(2)) if m else 0.0


def test_confusion_percentages_sum_to_100_per_non_empty_row():
    M = np.array([[1, 1, 1, 0], [5, 1, 0, 1], [0, 0, 0, 0]])  # 3 x 4: the last is unknown
    text = rp.confusion_annotations(M)
    assert len(text) == 3 and all(len(r) == 4 for r in text)
    for r, row in enumerate(text):
        total = sum(parse_percent(c) for c in row)
        assert total == pytest.approx(100.0 if M[r].sum() else 0.0, abs=1e-9)
    # Thirds round to 33.4 + 33.3 + 33.3 (largest remainder, first index on ties), not 99.9.
    assert text[0] == ["1\n33.4%", "1\n33.3%", "1\n33.3%", "0"]
    assert text[1] == ["5\n71.4%", "1\n14.3%", "0", "1\n14.3%"]
    assert text[2] == ["0", "0", "0", "0"]


def test_row_percentages_over_many_random_rows():
    rng = np.random.default_rng(3)
    M = rng.integers(0, 9, size=(40, 41)) * (rng.uniform(size=(40, 41)) < 0.6)
    M[5] = 0
    for decimals in (0, 1, 2):
        P = rp.row_percentages(M, decimals)
        sums = P.sum(axis=1)
        np.testing.assert_allclose(sums[M.sum(axis=1) > 0], 100.0, atol=1e-9)
        assert sums[5] == 0
        exact = 100.0 * M / np.maximum(M.sum(axis=1, keepdims=True), 1)
        # Largest remainder never moves a value by a full display step.
        assert np.abs(P - exact).max() < 10.0**-decimals
        assert np.all(P[M == 0] == 0)


def test_plot_confusion_with_unknown_column(tmp_path):
    labels = ["cup", "wrench", "pliers", "cable_adapter", "toy_manipulator", "toy_humanoid"]
    M = np.c_[np.diag([20, 19, 20, 18, 20, 17]), np.zeros(6, int)]
    M[1, 2], M[3, 6], M[5, 4], M[5, 6] = 1, 2, 2, 1
    out = rp.plot_confusion(tmp_path / "conf.png", M, labels, "demo", figsize=(8, 6), dpi=100)
    assert_picture(out, (800, 600))
    out = rp.plot_confusion(tmp_path / "sq.png", M[:, :6], labels)
    img = assert_picture(out, read_png(out).shape[1::-1])
    assert img.shape[1] > img.shape[0]


def test_plot_confusion_rejects_bad_input(tmp_path):
    M = np.eye(3, dtype=int)
    with pytest.raises(ValueError, match="labels"):
        rp.plot_confusion(tmp_path / "a.png", M, ["a", "b"])
    with pytest.raises(ValueError, match="labels"):
        rp.plot_confusion(tmp_path / "a.png", M, [])
    with pytest.raises(ValueError, match="labels"):
        rp.plot_confusion(tmp_path / "a.png", M, ["a", "", "c"])
    with pytest.raises(ValueError, match="matrix"):
        rp.plot_confusion(tmp_path / "a.png", np.ones((3, 5)), ["a", "b", "c"])
    with pytest.raises(ValueError, match="matrix"):
        rp.plot_confusion(tmp_path / "a.png", np.zeros((0, 0)), [])
    with pytest.raises(ValueError, match="matrix"):
        rp.confusion_annotations([[1, -1], [0, 2]])
    with pytest.raises(ValueError, match="matrix"):
        rp.confusion_annotations([[1.5, 0], [0, 2]])
    with pytest.raises(ValueError, match="decimals"):
        rp.row_percentages(M, -1)


# ----------------------------------------------------------------------------------------------
# Timings and scenes


def test_plot_timings_linear_and_log(tmp_path):
    rng = np.random.default_rng(1)
    stages = {
        "perception": rng.uniform(0.003, 0.005, 50),
        "recognition": rng.uniform(0.2, 0.3, 50),
        "transfer": [0.0004, 0.0005],
        "total": rng.uniform(0.25, 0.35, 50),
    }
    out = rp.plot_timings(tmp_path / "log.png", stages)
    assert_picture(out, (1200, round(max(3.0, 0.9 + 0.42 * 4) * 150)))
    out = rp.plot_timings(tmp_path / "lin.png", {"a": [0.1, 0.2], "b": [0.0, 0.05]}, log=False, figsize=(6, 3), dpi=100)
    assert_picture(out, (600, 300))


def test_plot_timings_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="stages"):
        rp.plot_timings(tmp_path / "a.png", {})
    with pytest.raises(ValueError, match=r"stages\['cpd'\]"):
        rp.plot_timings(tmp_path / "a.png", {"cpd": []})
    with pytest.raises(ValueError, match=r"stages\['cpd'\]"):
        rp.plot_timings(tmp_path / "a.png", {"cpd": [0.1, -0.2]})
    with pytest.raises(ValueError, match=r"stages\['cpd'\]"):
        rp.plot_timings(tmp_path / "a.png", {"cpd": [0.1, float("inf")]})


def table_scene():
    rng = np.random.default_rng(2)
    table = np.c_[rng.uniform(-0.3, 0.3, 4000), rng.uniform(-0.2, 0.2, 4000), np.zeros(4000)]
    a = blob(400, 1) + [0.1, 0.05, 0]
    b = blob(300, 2) * [1.5, 0.5, 0.4] + [-0.15, -0.05, 0]
    return np.vstack([table, a, b]), [a, b]


def test_plot_scene(tmp_path):
    cloud, clusters = table_scene()
    T = pose(rot(np.pi, 0, 0), clusters[0].mean(axis=0) + [0, 0, 0.05])
    out = rp.plot_scene(tmp_path / "scene.png", cloud, clusters, ["cup 0.004", "wrench"], (T, 0.05), title="scene")
    assert_picture(out, (1200, 600))
    out = rp.plot_scene(tmp_path / "none.png", cloud, [], [], None, views=("top",))
    assert_picture(out, (600, 600))


def test_plot_scene_rejects_bad_input(tmp_path):
    cloud, clusters = table_scene()
    with pytest.raises(ValueError, match="labels"):
        rp.plot_scene(tmp_path / "a.png", cloud, clusters, ["only one"])
    with pytest.raises(ValueError, match=r"clusters\[1\]"):
        rp.plot_scene(tmp_path / "a.png", cloud, [clusters[0], np.zeros((0, 3))], ["a", "b"])
    with pytest.raises(ValueError, match="scene_cloud"):
        rp.plot_scene(tmp_path / "a.png", np.zeros((4, 4)), clusters, ["a", "b"])
    with pytest.raises(ValueError, match="chosen"):
        rp.plot_scene(tmp_path / "a.png", cloud, clusters, ["a", "b"], (np.eye(4),))
    with pytest.raises(ValueError, match="scene_cloud"):
        rp.plot_scene(tmp_path / "a.png", np.zeros((0, 3)), [], [])


# ----------------------------------------------------------------------------------------------
# Tables and pages


def test_format_cell():
    assert rp.format_cell(12) == "12"
    assert rp.format_cell(np.int64(7)) == "7"
    assert rp.format_cell(0.123456) == "0.1235"
    assert rp.format_cell(12.3456) == "12.35"
    assert rp.format_cell(1234.56) == "1235"
    assert rp.format_cell(123456.7) == "123457"
    assert rp.format_cell(0.0000123) == "1.23e-05"
    assert rp.format_cell(0.0) == "0"
    assert rp.format_cell(float("nan")) == "nan"
    assert rp.format_cell(True) == "yes" and rp.format_cell(np.bool_(False)) == "no"
    assert rp.format_cell(None) == ""
    assert rp.format_cell("a\nb") == "a b"


def test_markdown_table():
    md = rp.markdown_table(
        ["category", "objects", "cpd time [s]", "ok"], [["cup", 20, 0.04213, True], ["a|b", 3, 12.5, False]]
    )
    lines = md.splitlines()
    assert len(lines) == 4 and md.endswith("\n")
    assert all(line.startswith("| ") and line.endswith(" |") for line in lines)
    assert len({len(line) for line in lines}) == 1  # padded columns
    cells = [c.strip() for c in re.split(r"(?<!\\)\|", lines[2])[1:-1]]
    assert cells == ["cup", "20", "0.04213", "yes"]
    assert "a\\|b" in lines[3]
    rule = [c.strip() for c in lines[1].strip("|").split("|")]
    assert rule[0].startswith(":") and rule[1].endswith(":") and rule[2].endswith(":")
    assert rule[3].startswith(":")  # bools are text, left-aligned
    centred = rp.markdown_table(["a", "b"], [[1, 2]], align="cl")
    assert centred.splitlines()[1] == "| :-: | :-- |"


def test_markdown_table_rejects_bad_input():
    with pytest.raises(ValueError, match="headers"):
        rp.markdown_table([], [])
    with pytest.raises(ValueError, match=r"rows\[1\]"):
        rp.markdown_table(["a", "b"], [[1, 2], [3]])
    with pytest.raises(ValueError, match="align"):
        rp.markdown_table(["a", "b"], [[1, 2]], align="lx")


def test_write_report(tmp_path):
    pics = tmp_path / "report" / "pictures"
    conf = rp.plot_confusion(pics / "confusion.png", np.eye(2, dtype=int) * 5, ["cup", "wrench"])
    outside = rp.plot_timings(tmp_path / "timings.png", {"cpd": [0.1, 0.2]})
    sections = [
        rp.Section(
            "Classification",
            "Accuracy **100%** on `2` categories.\n\n- cup\n- wrench",
            (["category", "objects", "accuracy"], [["cup", 5, 1.0], ["wrench", 5, 1.0]]),
            ["pictures/confusion.png"],
        ),
        rp.Section("Timing", "```\ngraspxfer demo --n 2\n```", images=[conf, outside]),
    ]
    index = rp.write_report(tmp_path / "report", "graspxfer demo", sections)
    assert index == tmp_path / "report" / "index.md"
    md = index.read_text()
    assert md.startswith("# graspxfer demo\n")
    assert "## Classification" in md and "## Timing" in md
    assert "| cup      |       5 |        1 |" in md
    assert "| wrench   |       5 |        1 |" in md
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert links == ["pictures/confusion.png", "pictures/confusion.png", "../timings.png"]
    for link in links:
        assert (index.parent / link).is_file()
    page = (index.parent / "index.html").read_text()
    assert page.startswith("<!DOCTYPE html>")
    assert re.findall(r'<img src="([^"]+)"', page) == links
    assert '<td style="text-align:left">wrench</td>' in page
    assert "<strong>100%</strong>" in page and "<code>2</code>" in page
    assert "<li>cup</li><li>wrench</li>" in page
    assert "<pre>graspxfer demo --n 2</pre>" in page
    # Deterministic: writing again gives the same bytes.
    before = md, page
    rp.write_report(tmp_path / "report", "graspxfer demo", sections)
    assert (index.read_text(), (index.parent / "index.html").read_text()) == before


def test_write_report_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="title"):
        rp.write_report(tmp_path, "", [])
    with pytest.raises(ValueError, match=r"sections\[0\].images\[0\]"):
        rp.write_report(tmp_path, "t", [rp.Section("a", images=["missing.png"])])
    with pytest.raises(ValueError, match=r"sections\[0\].table rows\[0\]"):
        rp.write_report(tmp_path, "t", [rp.Section("a", table=(["x", "y"], [[1]]))])
    with pytest.raises(ValueError, match=r"sections\[1\]"):
        rp.write_report(tmp_path, "t", [rp.Section("a"), "b"])
    assert not (tmp_path / "index.md").exists()


def test_import_does_not_load_matplotlib():
    # The same interpreter and environment as this test, so the same graspxfer is imported.
    code = "import sys, graspxfer, graspxfer.report; print('matplotlib' in sys.modules)"
    env = dict(os.environ)
    if env.get("PYTHONPATH"):
        env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p) for p in env["PYTHONPATH"].split(os.pathsep))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=Path(__file__).parent, env=env, check=True
    )
    assert out.stdout.strip() == "False"


def test_a_picture_without_matplotlib_names_the_extra_and_pages_still_work(hide_module, tmp_path):
    hide_module("matplotlib")
    with pytest.raises(graspxfer.MissingDependencyError, match=r"pip install 'graspxfer\[report\]'") as e:
        rp.plot_confusion(tmp_path / "c.png", [[1, 0], [0, 1]], ["a", "b"])
    assert isinstance(e.value, graspxfer.Error) and isinstance(e.value, ImportError)
    assert not (tmp_path / "c.png").exists()
    index = rp.write_report(tmp_path, "t", [rp.Section("a", text="no pictures", table=(["x"], [[1]]))])
    assert index.read_text().startswith("# t")
