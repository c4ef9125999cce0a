"""The fuzz seed corpus (fuzzing.py): files written by the library's own writers, hand-written
files in the style of other tools, and the shipped robot URDF.

Kept apart from the driver so that fuzzing.py stays a short entry point; the corpus is
deterministic, so a (seed, case index) pair names the same case on every machine.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

MANIFEST = "templates.json"


def _box_cloud(n: int, rng, size=(0.04, 0.03, 0.05)):
    import numpy as np

    pts = rng.uniform(-1.0, 1.0, size=(n, 3))
    k = rng.integers(0, 3, n)
    pts[np.arange(n), k] = np.sign(pts[np.arange(n), k] + 1e-12)
    return pts * np.asarray(size)


def _normals_of(pts):
    import numpy as np

    n = pts / np.linalg.norm(pts, axis=1, keepdims=True)
    return n


def make_seeds(folder: str | os.PathLike) -> list[str]:
    """Writes the seed corpus into `folder` (deterministic); returns the seed paths (files or
    template-database folders)."""
    import numpy as np

    import graspxfer
    from graspxfer import io

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(20261217)
    seeds: list[str] = []

    def add(p: Path) -> None:
        seeds.append(str(p))

    def put(name: str, data: bytes) -> None:
        """A hand-written seed file."""
        (folder / name).write_bytes(data)
        add(folder / name)

    pts = _box_cloud(40, rng)
    nrm = _normals_of(pts)
    for ext in ("pcd", "ply"):
        for mode, binary, compressed in (("ascii", False, False), ("binary", True, False), ("compressed", True, True)):
            if ext == "ply" and compressed:
                continue
            p = folder / f"cloud_{mode}.{ext}"
            io.write_cloud(p, pts[:12], binary=binary, compressed=compressed)
            add(p)
            p = folder / f"cloud_normals_{mode}.{ext}"
            io.write_cloud(p, pts[:8], nrm[:8], binary=binary, compressed=compressed)
            add(p)
    # colours, labels and an organised cloud with invalid points
    colors = rng.integers(0, 256, size=(6, 3)).astype(np.uint8)
    data = io.CloudData(pts[:6], normals=nrm[:6], colors=colors, labels=np.arange(6, dtype=np.uint32))
    organised_pts = pts[:6].copy()
    organised_pts[2] = np.nan
    organised = io.CloudData(organised_pts, width=3, height=2)
    for ext in ("pcd", "ply"):
        for binary in (False, True):
            p = folder / f"rich_{'bin' if binary else 'asc'}.{ext}"
            io.write_cloud_data(p, data, binary=binary)
            add(p)
            p = folder / f"organised_{'bin' if binary else 'asc'}.{ext}"
            io.write_cloud_data(p, organised, binary=binary)
            add(p)
    io.write_cloud_data(folder / "rich_compressed.pcd", data, binary=True, compressed=True)
    add(folder / "rich_compressed.pcd")
    # meshes
    verts = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]], float)
    tris = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], np.int32)
    mesh = io.Mesh(verts, tris)
    for name, binary in (("mesh_bin.ply", True), ("mesh_asc.ply", False), ("mesh.obj", False)):
        io.write_mesh(folder / name, mesh, binary=binary)
        add(folder / name)
    # files in the style of other tools
    put(
        "open3d_float_colours.ply",
        b"ply\nformat ascii 1.0\ncomment Created by Open3D\nelement vertex 3\nproperty double x\nproperty double y\n"
        b"property double z\nproperty float red\nproperty float green\nproperty float blue\nend_header\n"
        b"0 0 0 1 0 0\n0.1 0 0 0 1 0\n0 0.1 0 0 0 1\n",
    )
    put(
        "blender.obj",
        b"# Blender v2.93 OBJ File\nmtllib cube.mtl\no Cube\nv 0.1 0.1 -0.1\nv 0.1 -0.1 -0.1\nv 0.1 0.1 0.1\n"
        b"v 0.1 -0.1 0.1\nvt 0.625 0.5\nvn 0 1 0\nusemtl Material\ns off\nf 1/1/1 3/1/1 4/1/1 2/1/1\nf -1 -2 -3\n",
    )
    put(
        "pcl_organised.pcd",
        b"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\n"
        b"COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\n"
        b"0 0 1 4.808e+06\nnan nan nan 0\n0.1 0 1 4.808e+06\n0.1 0.1 1 4.808e+06\n",
    )
    put(
        "faces_with_list.ply",
        b"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        b"element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n",
    )
    # template databases
    grasp = graspxfer.Grasp(np.eye(4), 0.05, "top")
    for k, npts in enumerate((30, 25)):
        db_dir = folder / f"db{k}"
        cloud = _box_cloud(npts, rng)
        t = graspxfer.Template("mug", f"mug{k}", cloud, _normals_of(cloud) if k == 0 else None, [grasp])
        graspxfer.TemplateDatabase([t]).save(db_dir)
        if k == 1:
            # a hand-referenced user file next to the generated ones
            io.write_cloud(db_dir / "mug_scan.pcd", cloud, binary=False)
            m = json.loads((db_dir / MANIFEST).read_text())
            m["templates"].append({"name": "scan", "category": "mug", "cloud": "mug_scan.pcd", "grasps": []})
            (db_dir / MANIFEST).write_text(json.dumps(m, indent=2))
        add(db_dir)
    # planner configs
    cfg = graspxfer.PlannerConfig()
    for ext in ("json", "yaml"):
        cfg.save(folder / f"config.{ext}")
        add(folder / f"config.{ext}")
    put(
        "small.yaml",
        b"ik_seed: [0, 0, 0, 0, -1.5, 0]\nrecognition:\n  align:\n    fine_points: 300\n"
        b"    beta: 2.0\n  unknown_threshold: 0.01\nnum_threads: 1\n",
    )
    put(
        "small.json",
        b'{"ik_seed": [0, 0, 0, 0, -1.5, 0], "num_threads": 1, "recognition": {"align": {"keep": 3, "w": 0.1}}}',
    )
    # depth images, colour images, frames and intrinsics (RGB-D input)
    from graspxfer import _png

    depth_mm = (600 + 10 * rng.integers(0, 20, size=(6, 8))).astype(np.uint16)
    depth_mm[0, 0] = 0
    put("depth16.png", _png.encode_png(depth_mm))
    put("rgb8.png", _png.encode_png(rng.integers(0, 256, size=(6, 8, 3)).astype(np.uint8)))
    np.save(folder / "depth_m.npy", depth_mm.astype(np.float32) / 1000.0)
    add(folder / "depth_m.npy")
    K = np.array([[50.0, 0, 4], [0, 50.0, 3], [0, 0, 1]])
    np.savez(folder / "frame.npz", depth=depth_mm.astype(np.float32) / 1000.0, K=K)
    add(folder / "frame.npz")
    np.save(
        folder / "frame_dict.npy",
        np.array(
            {
                "depth": depth_mm.astype(np.float32) / 1000.0,
                "intrinsics_matrix": K,
                "image": np.zeros((6, 8, 3), np.uint8),
            },
            dtype=object,
        ),
        allow_pickle=True,
    )
    add(folder / "frame_dict.npy")
    put("intrinsics_fx.json", b'{"fx": 50, "fy": 50, "cx": 4, "cy": 3, "width": 8, "height": 6, "depth_scale": 0.001}')
    put(
        "intrinsics_ros.yaml",
        b"image_width: 8\nimage_height: 6\ncamera_matrix:\n  rows: 3\n"
        b"  cols: 3\n  data: [50, 0, 4, 0, 50, 3, 0, 0, 1]\n",
    )
    # the shipped robot, one of its link meshes (binary STL), an ASCII STL, and a small arm whose
    # links carry a mesh (beside it), a box, a cylinder and a sphere
    robots = Path(graspxfer.__file__).resolve().parent / "data" / "robots"
    urdf = robots / "fanuc_lrmate200id7l.urdf"
    if urdf.is_file():
        shutil.copy(urdf, folder / "robot.urdf")
        add(folder / "robot.urdf")
    link = robots / "fanuc_lrmate200id7l" / "collision" / "link_6.stl"
    if link.is_file():
        shutil.copy(link, folder / "link.stl")
        add(folder / "link.stl")
    put(
        "ascii.stl",
        b"solid t\n"
        + b"".join(
            b"facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 0.1 0 0\n  vertex 0 %s 0\n"
            b" endloop\nendfacet\n" % v
            for v in (b"0.1", b"0.2")
        )
        + b"endsolid t\n",
    )
    put("arm.urdf", ARM_URDF)
    return seeds


ARM_URDF = b"""<robot name="arm"><link name="base"/>
  <link name="l1"><collision><origin xyz="0 0 0.1" rpy="0 0 0"/><geometry><box size="0.1 0.1 0.2"/></geometry></collision>
    <collision><geometry><cylinder radius="0.04" length="0.3"/></geometry></collision></link>
  <link name="l2"><collision><geometry><mesh filename="link.stl" scale="1 1 1"/></geometry></collision>
    <collision><origin xyz="0.2 0 0"/><geometry><sphere radius="0.05"/></geometry></collision></link>
  <disable_collisions link1="base" link2="l2" reason="fuzz"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="0" velocity="0"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="0" velocity="0"/></joint></robot>
"""
