"""Regression tests for issue 14 (hardening), the readers: hostile or broken files given to the
YAML / JSON, URDF, PLY, PCD, depth-frame and template-database loaders.

Each test names the finding it covers. Cases that crashed or hung the process before the fix run
in a child process with a timeout (hardening_helpers.in_child), so a regression fails the test
instead of killing pytest.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import graspxfer
from graspxfer import io
from hardening_helpers import box, expect_child_raises, in_child

# ---------------------------------------------------------------------------- 1: YAML


def test_f1_yaml_alias_cycle(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("a: &a {b: *a}\n")
    out = expect_child_raises("", f"graspxfer.PlannerConfig.load({str(p)!r})")
    assert "c.yaml" in out


def test_f1_yaml_billion_laughs(tmp_path):
    p = tmp_path / "c.yaml"
    lines = ["l0: &l0 [x, x, x, x, x, x, x, x, x]"]
    for k in range(1, 10):
        lines.append(f"l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * 9) + "]")
    p.write_text("\n".join(lines) + "\n")
    expect_child_raises(
        "import resource; resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))",
        f"graspxfer.PlannerConfig.load({str(p)!r})",
        timeout=15,
    )


def test_f1_yaml_deep_flow_nesting(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("ik_seed: " + "[" * 100000 + "]" * 100000 + "\n")
    expect_child_raises("", f"graspxfer.PlannerConfig.load({str(p)!r})")


# ---------------------------------------------------------------------------- 2: deep JSON


def test_f2_deep_json_config(tmp_path):
    p = tmp_path / "c.json"
    p.write_text('{"ik_seed": ' + "[" * 100000 + "]" * 100000 + "}")
    out = expect_child_raises("", f"graspxfer.PlannerConfig.load({str(p)!r})")
    assert "deeper" in out


def test_f2_deep_json_manifest_tags(tmp_path):
    db = tmp_path / "db"
    graspxfer.TemplateDatabase(
        [graspxfer.Template("c", "n", box(), None, [graspxfer.Grasp(np.eye(4), 0.05, "g")])]
    ).save(db)
    m = (db / "templates.json").read_text()
    m = m.replace('"tags": []', '"tags": ' + "[" * 100000 + "]" * 100000)
    (db / "templates.json").write_text(m)
    expect_child_raises("", f"graspxfer.TemplateDatabase.load({str(db)!r})", "graspxfer.Error")


# ---------------------------------------------------------------------------- 4, 12: URDF


def test_f4_urdf_cycle_away_from_root():
    xml = (
        '<robot name="r"><link name="base"/><link name="a"/>'
        '<joint name="j" type="fixed"><parent link="a"/><child link="a"/></joint></robot>'
    )
    out = expect_child_raises("", f"graspxfer.Robot.from_urdf_string({xml!r}, 'base', 'a')", timeout=10)
    assert "'a'" in out


def test_f4_urdf_two_parent_joints():
    xml = (
        '<robot name="r"><link name="base"/><link name="a"/><link name="b"/>'
        '<joint name="j0" type="fixed"><parent link="base"/><child link="a"/></joint>'
        '<joint name="j1" type="fixed"><parent link="base"/><child link="b"/></joint>'
        '<joint name="j2" type="fixed"><parent link="a"/><child link="b"/></joint></robot>'
    )
    with pytest.raises(graspxfer.ConfigError, match="two parent joints"):
        graspxfer.Robot.from_urdf_string(xml, "base", "b")


def test_f12_urdf_deeply_nested_is_rejected_fast():
    setup = "xml = '<robot name=\"r\"><link name=\"base\"/>' + '<a>' * 30000 + '</a>' * 30000 + '</robot>'"
    out = expect_child_raises(setup, "graspxfer.Robot.from_urdf_string(xml, 'base', 'base')", timeout=8)
    assert "nested" in out


def test_f12_urdf_many_elements_is_rejected_fast(tmp_path):
    p = tmp_path / "r.urdf"
    p.write_text(
        '<robot name="r"><link name="base"/>' + "".join(f"<link name='x{k}'/>" for k in range(30000)) + "</robot>"
    )
    expect_child_raises("", f"graspxfer.Robot.from_urdf({str(p)!r}, 'base', 'base')", timeout=8)


def test_f4_shipped_robot_still_loads():
    assert graspxfer.Robot.fanuc_lr_mate_200id_7l().dof == 6


# ---------------------------------------------------------------------------- 5, 6, 9: PLY


PLY_HEAD = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"


def _refused(path: Path, text: str, match: str, read=io.read_cloud) -> None:
    """Reading `text`, written to `path`, with `read` raises a FileFormatError matching `match`."""
    path.write_text(text)
    with pytest.raises(graspxfer.FileFormatError, match=match):
        read(path)


def test_f5_ply_mixed_colour_types(tmp_path):
    p = tmp_path / "c.ply"
    p.write_text(
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
        "property float red\nproperty float green\nproperty uchar blue\nend_header\n"
        "0 0 0 0.5 0.5 7\n1 1 1 0.1 0.2 9\n"
    )
    expect_child_raises("", f"io.read_cloud_data({str(p)!r})", "graspxfer.FileFormatError")


def test_f6_ply_huge_element_without_properties(tmp_path):
    p = tmp_path / "c.ply"
    p.write_text(PLY_HEAD + "element face 9223372036854775807\nend_header\n0 0 0\n1 1 1\n")
    expect_child_raises("", f"io.read_mesh({str(p)!r})", "graspxfer.FileFormatError", timeout=10)
    expect_child_raises("", f"io.read_cloud({str(p)!r})", "graspxfer.FileFormatError", timeout=10)


def test_f9_ply_obj_info_does_not_invent_points(tmp_path):
    text = (
        "ply\nformat ascii 1.0\nobj_info num_cols 60\nelement vertex 2\nproperty float x\n"
        "property float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n"
    )
    _refused(tmp_path / "c.ply", text, "num_cols")


def test_f9_organised_ply_written_by_pcl_reads_back(tmp_path):
    pts = box(6)
    io.write_cloud_data(tmp_path / "o.ply", io.CloudData(pts, width=3, height=2), binary=True)
    d = io.read_cloud_data(tmp_path / "o.ply")
    assert d.points.shape == (6, 3)


def test_f9_ply_data_after_last_element(tmp_path):
    _refused(tmp_path / "c.ply", PLY_HEAD + "end_header\n0 0 0\n1 1 1\n2 2 2\n", "after the last")
    io.write_cloud(tmp_path / "b.ply", box(5), binary=True)
    (tmp_path / "b.ply").write_bytes((tmp_path / "b.ply").read_bytes() + b"\x01\x02\x03\x04")
    with pytest.raises(graspxfer.FileFormatError, match="after the last"):
        io.read_cloud(tmp_path / "b.ply")


@pytest.mark.parametrize(
    "name,binary,old,new",
    [
        ("b.ply", True, b"property float z", b"property uchar z"),
        ("a.ply", False, b"format ascii", b"format binary_little_endian"),
    ],
    ids=["shrunk_property_type", "ascii_relabelled_binary"],
)
def test_f9_ply_header_edited_to_lie(tmp_path, name, binary, old, new):
    io.write_cloud(tmp_path / name, box(5), binary=binary)
    data = (tmp_path / name).read_bytes().replace(old, new, 1)
    (tmp_path / name).write_bytes(data)
    with pytest.raises(graspxfer.FileFormatError):
        io.read_cloud(tmp_path / name)


# ---------------------------------------------------------------------------- 7: exception types


def test_f7_non_utf8_in_message_is_file_format_error(tmp_path):
    p = tmp_path / "c.pcd"
    p.write_bytes(
        b"VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
        b"POINTS 1\nDATA ascii\n1 2 \xde\n"
    )
    with pytest.raises(graspxfer.FileFormatError, match=r"\\xde"):
        io.read_cloud(p)


@pytest.mark.parametrize(
    "ext,text",
    [
        ("json", b'{"num_threads": 1e99999}'),
        ("yaml", b"? [a, b]\n: 1\n"),
        ("yaml", b'segmentation: {roi_frame: "\xde\xad"}\n'),
        ("yaml", b"num_threads: \xde\n"),
    ],
)
def test_f7_config_rejections_are_config_errors(tmp_path, ext, text):
    p = tmp_path / f"c.{ext}"
    p.write_bytes(text)
    with pytest.raises(graspxfer.ConfigError):
        graspxfer.PlannerConfig.load(p)


def test_f7_non_utf8_file_name(tmp_path):
    name = os.fsdecode(bytes(tmp_path) + b"/\xde\xad.pcd")
    Path(name).write_bytes(b"junk")
    with pytest.raises(graspxfer.FileFormatError):
        io.read_cloud(name)
    with pytest.raises(graspxfer.FileFormatError):
        io.read_cloud(os.fsencode(name))
    cfg = os.fsdecode(bytes(tmp_path) + b"/\xde\xad.yaml")
    Path(cfg).write_bytes(b"num_threads: 2\n")
    assert graspxfer.PlannerConfig.load(cfg).num_threads == 2
    with pytest.raises(graspxfer.ConfigError):
        graspxfer.PlannerConfig.load(os.fsdecode(bytes(tmp_path) + b"/\xff.json"))


# ---------------------------------------------------------------------------- 11: binary PCD


def test_f11_binary_pcd_size_lie(tmp_path):
    io.write_cloud(tmp_path / "b.pcd", box(10), binary=True)
    data = (tmp_path / "b.pcd").read_bytes()
    for old, new in ((b"SIZE 4 4 4", b"SIZE 4 4 2"), (b"COUNT 1 1 1", b"COUNT 1 1 2")):
        lie = data.replace(old, new, 1) + b"\x00" * 64
        (tmp_path / "l.pcd").write_bytes(lie)
        with pytest.raises(graspxfer.FileFormatError):
            io.read_cloud(tmp_path / "l.pcd")


def test_f11_compressed_relabelled_binary(tmp_path):
    io.write_cloud(tmp_path / "c.pcd", box(200), binary=True, compressed=True)
    data = (tmp_path / "c.pcd").read_bytes().replace(b"DATA binary_compressed", b"DATA binary", 1)
    (tmp_path / "c.pcd").write_bytes(data + b"\x00" * 4096)
    with pytest.raises(graspxfer.FileFormatError):
        io.read_cloud(tmp_path / "c.pcd")


# ---------------------------------------------------------------------------- 15: smaller ones


def test_f15_duplicate_json_keys(tmp_path):
    (tmp_path / "c.json").write_text('{"num_threads": 1, "num_threads": 2}')
    with pytest.raises(graspxfer.ConfigError, match="duplicate"):
        graspxfer.PlannerConfig.load(tmp_path / "c.json")
    db = tmp_path / "db"
    graspxfer.TemplateDatabase([graspxfer.Template("c", "n", box())]).save(db)
    text = (db / "templates.json").read_text().replace('"units": "m"', '"units": "m", "units": "m"')
    (db / "templates.json").write_text(text)
    with pytest.raises(graspxfer.ConfigError, match="duplicate"):
        graspxfer.TemplateDatabase.load(db)


def test_f15_fifo_does_not_block(tmp_path):
    os.mkfifo(tmp_path / "x.pcd")
    out = expect_child_raises(
        "", f"io.read_cloud({str(tmp_path / 'x.pcd')!r})", "graspxfer.FileFormatError", timeout=10
    )
    assert "regular file" in out


def test_f15_pcd_width_beyond_int(tmp_path):
    text = (
        "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2147483648\nHEIGHT 0\n"
        "POINTS 0\nDATA ascii\n"
    )
    _refused(tmp_path / "w.pcd", text, "WIDTH", io.read_cloud_data)


def test_fuzz_finds_ply_indented_header_line_and_range_grid_overflow(tmp_path):
    # found by the fuzz suite: PCL asserts on an indented header line; a list length of 2^64 - 1
    # wrapped the ascii check's bound
    io.write_cloud(tmp_path / "b.ply", box(5), binary=True)
    data = (tmp_path / "b.ply").read_bytes().replace(b"\nproperty float y", b"\n property float y", 1)
    (tmp_path / "i.ply").write_bytes(data)
    expect_child_raises("", f"io.read_cloud({str(tmp_path / 'i.ply')!r})", "graspxfer.FileFormatError")
    pts = box(6)
    pts[2] = np.nan
    io.write_cloud_data(tmp_path / "g.ply", io.CloudData(pts, width=3, height=2), binary=False)
    text = (tmp_path / "g.ply").read_bytes()
    head, body = text.split(b"end_header\n")
    lines = body.split(b"\n")
    lines[5] = b"18446744073709551615 0"  # first range_grid cell
    (tmp_path / "g2.ply").write_bytes(head + b"end_header\n" + b"\n".join(lines))
    expect_child_raises("", f"io.read_cloud_data({str(tmp_path / 'g2.ply')!r})", "graspxfer.FileFormatError")
    lines[5] = b"1 4000"  # vertex index out of range
    (tmp_path / "g3.ply").write_bytes(head + b"end_header\n" + b"\n".join(lines))
    expect_child_raises("", f"io.read_cloud_data({str(tmp_path / 'g3.ply')!r})", "graspxfer.FileFormatError")
    assert io.read_cloud_data(tmp_path / "g.ply").points.shape == (5, 3)


def test_a_template_cloud_that_is_a_fifo_is_called_a_fifo_not_missing(tmp_path):
    db = tmp_path / "db"
    graspxfer.TemplateDatabase([graspxfer.Template("c", "n", box())]).save(db)
    cloud = next(db.glob("*.pcd"))
    cloud.unlink()
    os.mkfifo(cloud)
    out = expect_child_raises(
        "", f"graspxfer.TemplateDatabase.load({str(db)!r})", "graspxfer.FileFormatError", timeout=10
    )
    assert "a FIFO" in out and "no such" not in out


def _object_npy(payload: bytes) -> bytes:
    import io as sio

    h = sio.BytesIO()
    np.lib.format.write_array_header_1_0(h, {"descr": "|O", "fortran_order": False, "shape": ()})
    return h.getvalue() + payload


def test_a_pickled_frame_cannot_make_an_array_no_byte_of_the_file_fills(tmp_path):
    import pickle

    try:
        from numpy._core.multiarray import _reconstruct
    except ImportError:  # numpy < 2
        from numpy.core.multiarray import _reconstruct

    class Uninitialised:  # numpy's own pickling opcode, at a shape of 10^8 and no data after it
        def __reduce__(self):
            return (_reconstruct, (np.ndarray, (10**8,), b"b"))

    p = tmp_path / "frame.npy"
    p.write_bytes(_object_npy(pickle.dumps({"depth": Uninitialised()}, protocol=4)))
    assert p.stat().st_size < 400
    with pytest.raises(graspxfer.FileFormatError, match=r"shape \(100000000,\)"):
        graspxfer.io.read_depth(p)
    # A real GraspNet-style pickled frame still reads.
    ok = tmp_path / "ok.npy"
    np.save(ok, np.array({"depth": np.full((4, 5), 0.7), "K": np.eye(3)}, dtype=object), allow_pickle=True)
    assert graspxfer.io.read_depth(ok).shape == (4, 5)


def test_array_headers_that_declare_more_than_the_file_holds_are_refused_before_allocating(tmp_path):
    import io as sio
    import resource
    import zipfile

    header = sio.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (20000, 20000)})
    buf = sio.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("depth.npy", header.getvalue() + bytes(64))  # 3.2 GB declared in a few hundred bytes
    (tmp_path / "bomb.npz").write_bytes(buf.getvalue())
    (tmp_path / "bomb.npy").write_bytes(header.getvalue() + bytes(64))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    for name in ("bomb.npz", "bomb.npy"):
        with pytest.raises(graspxfer.FileFormatError, match="declares a .20000, 20000. float64 array"):
            graspxfer.io.read_depth(tmp_path / name)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before < 100 * 1024  # kB: nothing like 3.2 GB
    # An .npz whose member declares fewer bytes than 256 MiB but more than it holds.
    buf = sio.BytesIO()
    small = sio.BytesIO()
    np.lib.format.write_array_header_1_0(small, {"descr": "<f8", "fortran_order": False, "shape": (1000, 1000)})
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("depth.npy", small.getvalue() + bytes(80))
    (tmp_path / "short.npz").write_bytes(buf.getvalue())
    with pytest.raises(graspxfer.FileFormatError, match="holds only"):
        graspxfer.io.read_depth(tmp_path / "short.npz")
    # Real frames still read.
    np.savez_compressed(tmp_path / "ok.npz", depth=np.ones((48, 64), np.float32), K=np.eye(3))
    assert graspxfer.io.read_depth(tmp_path / "ok.npz").shape == (48, 64)


# ---------------------------------------------------------------------------- readers: bytes read once


_MIXED_PLY = (
    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
    "property float red\nproperty float green\nproperty uchar blue\nend_header\n"
    "0 0 0 0.5 0.5 7\n1 1 1 0.1 0.2 9\n"
)


@pytest.mark.parametrize("mode", ["rewrite-in-place", "swap-by-rename"])
def test_reading_a_cloud_that_another_process_changes_never_crashes(tmp_path, mode):
    good = tmp_path / "good.pcd" if mode == "rewrite-in-place" else tmp_path / "good.ply"
    io.write_cloud(good, np.random.default_rng(0).uniform(-0.1, 0.1, (20000, 3)))
    bad = tmp_path / "bad.ply"
    bad.write_text(_MIXED_PLY)  # what the checks refuse and PCL aborts on
    target = tmp_path / ("scan" + good.suffix)
    target.write_bytes(good.read_bytes())
    # A camera process: rewrites the file in place (truncate, then write), or swaps files in by
    # rename between a reader's checks and its parse.
    changer = subprocess.Popen(
        [
            sys.executable,
            "-c",
            textwrap.dedent(f"""
        import os, time
        good, bad, target = open({str(good)!r}, 'rb').read(), open({str(bad)!r}, 'rb').read(), {str(target)!r}
        end = time.time() + 4
        k = 0
        while time.time() < end:
            k += 1
            if {mode == "rewrite-in-place"}:
                with open(target, 'r+b') as f:
                    f.truncate(len(good) // (2 + k % 3))
                    f.seek(0)
                    f.write(good)
            else:
                tmp = target + '.new'
                open(tmp, 'wb').write(bad if k % 2 else good)
                os.replace(tmp, target)
    """),
        ]
    )
    try:
        out = in_child(
            f"""
import graspxfer, time
from graspxfer import io
ok = refused = 0
end = time.time() + 3.5
while time.time() < end:
    try:
        pts = io.read_cloud({str(target)!r})
        assert pts.shape[1] == 3
        ok += 1
    except graspxfer.FileFormatError:
        refused += 1
print("READS", ok, refused)
""",
            60,
        )
    finally:
        changer.wait(30)
    ok, refused = map(int, out.split()[1:3])
    assert ok + refused > 20 and ok > 0, out  # it kept reading: the good file reads, no crash
