"""Synthetic test shapes, rotations, grasp frames and the plan CLI's inputs shared by the Python tests
(metres, radians)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: The published FANUC LR Mate 200iD/7L kinematics (the xacro macro's joint origins and axes, all
#: rpy zero), base_link -> link_6: (joint origin xyz, axis) per joint.
FANUC_JOINTS = [
    ((0, 0, 0.330), (0, 0, 1)),
    ((0.050, 0, 0), (0, 1, 0)),
    ((0, 0, 0.440), (0, -1, 0)),
    ((0, 0, 0.035), (-1, 0, 0)),
    ((0.420, 0, 0), (0, -1, 0)),
    ((0.080, 0, 0), (-1, 0, 0)),
]

#: The 12 triangles of a box whose corners go round the bottom face counter-clockwise seen from
#: above, (-x, -y), (+x, -y), (+x, +y), (-x, +y), then the same round the top face (corners 4-7),
#: wound counter-clockwise seen from outside (outward normals).
CUBE_TRIANGLES = (
    *((0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7)),  # bottom (-z), top (+z)
    *((0, 1, 5), (0, 5, 4), (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6), (3, 0, 4), (3, 4, 7)),  # the sides
)


def mug(
    n: int, seed: int, *, tube: float = 0.005, handle_radius: float = 0.03, wall: float = 0.65, bottom: float = 0.85
) -> np.ndarray:
    """n points of a mug: wall (radius 4 cm, height 10 cm), bottom disc and a handle on +x.

    A point lies on the wall when its uniform pick is below `wall`, else on the bottom when below
    `bottom`, else on the handle: a half
    torus of major radius 2.5 cm (horizontal) by `handle_radius` (vertical) and tube radius `tube`.
    """
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * np.pi, n)
    pick = rng.uniform(size=n)
    side = np.c_[0.04 * np.cos(a), 0.04 * np.sin(a), rng.uniform(0, 0.1, n)]
    r = 0.04 * np.sqrt(rng.uniform(size=n))
    disc = np.c_[r * np.cos(a), r * np.sin(a), np.zeros(n)]
    b = np.pi * (rng.uniform(size=n) - 0.5)
    handle = np.c_[0.04 + 0.025 * np.cos(b) + tube * np.cos(a), tube * np.sin(a), 0.05 + handle_radius * np.sin(b)]
    return np.where((pick < wall)[:, None], side, np.where((pick < bottom)[:, None], disc, handle))


def rot(rx: float, ry: float, rz: float) -> np.ndarray:
    """Rz @ Ry @ Rx."""
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def rodrigues(axis, angle: float) -> np.ndarray:
    """The rotation by `angle` about `axis` (any length)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def standing_box(h: float = 0.002) -> np.ndarray:
    """Surface of [-0.02, 0.02]^2 x [0, 0.1] on a grid of step h (standing on the table z = 0)."""
    g = [np.round(np.arange(lo, hi + 1e-12, h), 9) for lo, hi in [(-0.02, 0.02), (-0.02, 0.02), (0.0, 0.1)]]
    X, Y, Z = np.meshgrid(*g, indexing="ij")
    p = np.c_[X.ravel(), Y.ravel(), Z.ravel()]
    on = (
        np.isclose(np.abs(p[:, 0]), 0.02)
        | np.isclose(np.abs(p[:, 1]), 0.02)
        | np.isclose(p[:, 2], 0.0)
        | np.isclose(p[:, 2], 0.1)
    )
    return p[on]


def grasp_frame(approach, centre) -> np.ndarray:
    """Grasp pose at `centre`: approach (z) along `approach`, closing (y) along world y."""
    T = np.eye(4)
    T[:3, 1] = [0, 1, 0]
    T[:3, 2] = np.asarray(approach, float) / np.linalg.norm(approach)
    T[:3, 0] = np.cross(T[:3, 1], T[:3, 2])
    T[:3, 3] = centre
    return T


def top_down(centre=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Grasp frame above `centre`: approach straight down (z = -world z), closing along world y."""
    return grasp_frame([0, 0, -1], centre)


def cup_scene_plan_argv(folder: Path, templates, config) -> tuple[object, list[str]]:
    """Writes the inputs of `graspxfer plan` into `folder`: the database of `templates` (TemplateSpecs),
    a one-cup scene cloud (sim.scene_cloud seed 4) and `config`. Returns the scene and the argv
    (--scene, --templates, --config, --out plan.json), to which a test adds its own options."""
    from graspxfer import demo, io, sim

    demo.demo_database(templates).save(str(folder / "templates"))
    scene = sim.scene_cloud(["cup"], seed=4)
    io.write_cloud(str(folder / "scene.pcd"), scene.cloud)
    config.save(str(folder / "cell.yaml"))
    argv = ["plan", "--scene", str(folder / "scene.pcd"), "--templates", str(folder / "templates")]
    return scene, argv + ["--config", str(folder / "cell.yaml"), "--out", str(folder / "plan.json")]
