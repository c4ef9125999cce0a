"""The demo's data sets: category templates, test objects and multi-object scenes.

Each generator draws its shapes, placements, surface samples and noise from independent streams of
one seed (graspxfer.sim.objects for the shapes, graspxfer.sim.sensor for the clouds), so the same
arguments always give identical arrays.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np

from .._core import Grasp
from ..templates import Template
from .meshes import Mesh, _box, _inv, _look_at, _merge, _pose, _rot, _transform
from .objects import CATEGORIES, DemoObject, _check_category, make_object
from .sensor import (
    FULL_VIEW_DISTANCE,
    View,
    _camera,
    _check_sensor_args,
    _face_eye,
    _rig_views,
    _sense,
    _sense_alone,
    _surface_samples,
)

__all__ = [
    "DemoSet",
    "Scene",
    "TemplateSpec",
    "TestObject",
    "make_demo",
    "make_template",
    "make_test_object",
    "ARRANGEMENTS",
    "make_test_set",
    "scene_cloud",
]


@dataclass(frozen=True, eq=False)
class TemplateSpec:
    """A category's source object: the library's Template (cloud, normals and taught grasps, object
    frame) with the mesh it was sensed from. category, name, cloud, normals and grasps read through
    to the template."""

    template: Template
    mesh: Mesh  # object frame

    @property
    def category(self) -> str:
        return self.template.category

    @property
    def name(self) -> str:
        return self.template.name

    @property
    def cloud(self) -> np.ndarray:
        """(N, 3) float64, object frame."""
        return self.template.cloud

    @property
    def normals(self) -> np.ndarray:
        """(N, 3) unit normals."""
        return self.template.normals

    @property
    def grasps(self) -> list[Grasp]:
        """The taught grasps, T_object_grasp."""
        return self.template.grasps


@dataclass(frozen=True, eq=False)
class TestObject:
    """A test configuration as the sensor sees it; cloud in the camera frame."""

    __test__ = False  # not a pytest class

    category: str
    name: str
    cloud: np.ndarray  # (N, 3) float64, camera frame
    normals: np.ndarray  # (N, 3) unit normals, camera frame
    T_camera_object: np.ndarray  # (4, 4)
    T_camera_table: np.ndarray  # (4, 4)
    mesh: Mesh  # object frame (ground truth)
    grasps: tuple[Grasp, ...]  # ground-truth grasps on this member, T_object_grasp


@dataclass(frozen=True, eq=False)
class Scene:
    """Several objects on a table, seen as one cloud in the camera frame."""

    cloud: np.ndarray  # (N, 3) camera frame, table points included
    normals: np.ndarray  # (N, 3)
    labels: np.ndarray  # (N,) int64: index into objects, -1 for the table
    background: np.ndarray  # (M, 3) the empty table seen by the same sensor (camera frame)
    objects: tuple[TestObject, ...]  # each with its points of the scene cloud (occlusions kept)
    T_camera_table: np.ndarray  # (4, 4)


@dataclass(frozen=True, eq=False)
class DemoSet:
    """Everything the demo needs: one template and n test objects per category."""

    templates: tuple[TemplateSpec, ...]  # in CATEGORIES order
    test_objects: tuple[TestObject, ...]  # grouped by category, in CATEGORIES order
    T_camera_table: np.ndarray  # (4, 4)


_TEMPLATE_STREAM, _TEST_STREAM, _SCENE_STREAM = 1, 2, 3

#: Each category's Template.min_rigid_coverage: how little of a part the template's rigid fit may
#: cover and the part still be of the category. Computed by benchmarks/calibrate_demo.py from 60
#: generated parts per category and view at calibration seed 1000 (no test, benchmark or demo run
#: uses it): the least coverage less 0.1. The cables bend and the toys articulate far; the
#: wrenches hardly vary.
RIGID_COVERAGE_FLOOR: dict[str, float] = {
    "cup": 0.55,
    "wrench": 0.85,
    "pliers": 0.69,
    "cable_adapter": 0.05,
    "toy_manipulator": 0.41,
    "toy_humanoid": 0.33,
}


def _streams(*key: int) -> list[np.random.Generator]:
    """Independent generators for shape, placement, surface samples and noise."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(list(key)).spawn(4)]


def make_template(
    category: str,
    seed: int = 0,
    *,
    view: View = "full",
    voxel: float = 0.005,
    noise: float = 0.001,
    T_camera_table: Optional[np.ndarray] = None,
    baseline: float = 0.12,
) -> TemplateSpec:
    """The category's source object with its taught grasps, sensed at rest at the table origin.

    The shape is fixed; seed drives only the surface samples and the noise. Cloud, normals and
    grasps are in the object frame.
    """
    ci = _check_category(category)
    _check_sensor_args(view, voxel, noise)
    T_ct = _camera(T_camera_table)
    _, _, sample_rng, noise_rng = _streams(int(seed), _TEMPLATE_STREAM, ci)
    obj = make_object(category, variant="template")
    placed = _transform(obj.mesh, obj.T_table_object)
    T_object_table = _inv(obj.T_table_object)
    cloud, normals = _sense_alone(placed, T_ct, T_object_table, view, voxel, noise, baseline, sample_rng, noise_rng)
    template = Template(
        category, f"{category}_template", np.ascontiguousarray(cloud), np.ascontiguousarray(normals), list(obj.grasps)
    )
    template.min_rigid_coverage = RIGID_COVERAGE_FLOOR[category]
    return TemplateSpec(template, obj.mesh)


def _place(obj: DemoObject, rng: np.random.Generator, xy_range: tuple[float, float]) -> np.ndarray:
    x, y = rng.uniform(-xy_range[0], xy_range[0]), rng.uniform(-xy_range[1], xy_range[1])
    return _pose(_rot([0, 0, 1], rng.uniform(0, 2 * np.pi)), [x, y, 0.0]) @ obj.T_table_object


def make_test_object(
    category: str,
    i: int,
    seed: int = 0,
    *,
    view: View = "full",
    voxel: float = 0.005,
    noise: float = 0.001,
    T_camera_table: Optional[np.ndarray] = None,
    baseline: float = 0.12,
) -> TestObject:
    """Object i of make_test_set(category, n, seed, ...) for any n > i, made alone: a random member
    of the category at a random table position and yaw, sensed alone.

    It depends only on (seed, category, i) and the sensor arguments, so a batch can make each
    object where it is planned (graspxfer.demo does, on its workers) and get the same arrays.
    """
    ci = _check_category(category)
    _check_sensor_args(view, voxel, noise)
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or i < 0:
        raise ValueError(f"i: expected a non-negative whole number, got {i!r}")
    T_ct = _camera(T_camera_table)
    shape_rng, place_rng, sample_rng, noise_rng = _streams(int(seed), _TEST_STREAM, ci, int(i))
    obj = make_object(category, shape_rng)
    T_to = _place(obj, place_rng, (0.15, 0.10))
    placed = _transform(obj.mesh, T_to)
    cloud, normals = _sense_alone(placed, T_ct, T_ct, view, voxel, noise, baseline, sample_rng, noise_rng)
    return TestObject(category, f"{category}_{int(i):02d}", cloud, normals, T_ct @ T_to, T_ct, obj.mesh, obj.grasps)


def make_test_set(
    category: str,
    n: int = 20,
    seed: int = 0,
    *,
    view: View = "full",
    voxel: float = 0.005,
    noise: float = 0.001,
    T_camera_table: Optional[np.ndarray] = None,
    baseline: float = 0.12,
) -> list[TestObject]:
    """n random members of a category, each at a random table position and yaw, sensed alone.

    Object i depends only on (seed, category, i), so a smaller n gives a prefix of a larger one;
    make_test_object(category, i, seed, ...) makes it alone.
    """
    _check_category(category)
    _check_sensor_args(view, voxel, noise)
    if n < 0:
        raise ValueError(f"n: expected a non-negative count, got {n}")
    T_ct = _camera(T_camera_table)
    return [
        make_test_object(category, i, seed, view=view, voxel=voxel, noise=noise, T_camera_table=T_ct, baseline=baseline)
        for i in range(n)
    ]


def make_demo(
    seed: int = 0,
    n_per_category: int = 20,
    *,
    view: View = "full",
    voxel: float = 0.005,
    noise: float = 0.001,
    T_camera_table: Optional[np.ndarray] = None,
) -> DemoSet:
    """One template and n_per_category test objects for every category."""
    T_ct = _camera(T_camera_table)
    templates = tuple(make_template(c, seed, voxel=voxel, noise=noise, T_camera_table=T_ct) for c in CATEGORIES)
    tests = tuple(
        o
        for c in CATEGORIES
        for o in make_test_set(c, n_per_category, seed, view=view, voxel=voxel, noise=noise, T_camera_table=T_ct)
    )
    return DemoSet(templates, tests, T_ct)


_RING = np.array([[a, b] for a in (-1, 0, 1) for b in (-1, 0, 1)])  # a grid cell and its neighbours
ARRANGEMENTS: tuple[str, ...] = ("apart", "touching", "stacked")
Arrangement = Literal["apart", "touching", "stacked"]


def _place_touching(
    objs: Sequence[DemoObject], rng: np.random.Generator, half: np.ndarray, stacked: bool
) -> list[np.ndarray]:
    """Table poses for objects that touch (scene_cloud's "touching" and "stacked")."""
    cell = 0.002
    shape = tuple(int(np.ceil(2 * h / cell)) for h in half)
    top = np.full(shape, -np.inf)  # highest surface point placed over each cell
    samples = [_surface_samples(o.mesh, np.random.default_rng(0), cell)[0] for o in objs]

    def cells(points: np.ndarray, T: np.ndarray):
        q = points @ T[:3, :3].T + T[:3, 3]
        ij = np.floor((q[:, :2] + half) / cell).astype(np.int64)
        return ij, q[:, 2], np.all((ij >= 0) & (ij < shape), axis=1)

    def occupy(ij: np.ndarray, z: np.ndarray) -> None:
        np.maximum.at(top, (ij[:, 0], ij[:, 1]), z)

    poses: list[np.ndarray] = []
    n_ground = len(objs) - 1 if stacked else len(objs)
    for k in range(n_ground):
        o = objs[k]
        if k == 0:
            # The first object near the middle of the table.
            T = _place(o, rng, (0.25 * half[0], 0.25 * half[1]))
            ij, z, inside = cells(samples[k], T)
            occupy(ij[inside], z[inside])
            poses.append(T)
            continue
        placed_xy = np.mean([P[:2, 3] for P in poses], axis=0)
        for _ in range(200):
            yaw, phi = rng.uniform(0, 2 * np.pi, size=2)
            u = np.array([np.cos(phi), np.sin(phi)])
            base = _pose(_rot([0, 0, 1], yaw)) @ o.T_table_object
            # From the placed objects' middle outwards, 1 mm at a time, to the first free footprint.
            T = None
            for d in np.arange(0.0, float(2 * half.max()), 0.001):
                Tc = base.copy()
                Tc[:2, 3] += placed_xy + d * u
                ij, z, inside = cells(samples[k], Tc)
                if inside.mean() < 0.98:
                    break  # off the table in this direction
                if not np.isfinite(top[ij[inside, 0], ij[inside, 1]]).any():
                    T = Tc
                    break
            if T is not None:
                occupy(ij[inside], z[inside])
                poses.append(T)
                break
        else:
            raise ValueError(
                f"categories: cannot place {len(objs)} touching objects on a {2 * half[0]} x {2 * half[1]} m table"
            )
    if stacked:
        # The last object over the first one's middle, lifted until it clears what lies below.
        o, k = objs[-1], len(objs) - 1
        T = _pose(_rot([0, 0, 1], rng.uniform(0, 2 * np.pi))) @ o.T_table_object
        T[:2, 3] += poses[0][:2, 3]
        ij, z, inside = cells(samples[k], T)
        below = top[ij[inside, 0], ij[inside, 1]]
        lift = np.max(np.where(np.isfinite(below), below - z[inside], 0.0), initial=0.0)
        T[2, 3] += lift + 0.001
        poses.append(T)
    return poses


def scene_cloud(
    categories: Sequence[str],
    seed: int = 0,
    *,
    view: View = "full",
    voxel: float = 0.005,
    noise: float = 0.001,
    T_camera_table: Optional[np.ndarray] = None,
    table_size: tuple[float, float] = (0.6, 0.45),
    baseline: float = 0.12,
    arrangement: Arrangement = "apart",
) -> Scene:
    """Random members of the given categories on a table, seen as one cloud.

    arrangement: "apart" places them with one 5 mm cell of clearance between their footprints;
    "touching" slides each object, from a random direction, against those already placed until
    their footprints (seen from above, on a 2 mm grid) are within one cell; "stacked" is
    "touching" with the last object resting on top of the first (lifted until it clears the
    surface below, 1 mm above it). Clutter for segmentation, with the ground truth in labels.

    The cloud includes the table top (table_size, centred at the table origin); labels say which
    object (index into categories) or the table (-1) each point comes from. background is the empty
    table seen by the same sensor, as a perception stage's workspace snapshot.
    """
    for c in categories:
        _check_category(c)
    _check_sensor_args(view, voxel, noise)
    if arrangement not in ARRANGEMENTS:
        raise ValueError(f"arrangement: expected one of {', '.join(ARRANGEMENTS)}, got {arrangement!r}")
    if arrangement == "stacked" and len(categories) < 2:
        raise ValueError("arrangement: 'stacked' needs at least two categories (one rests on another)")
    T_ct = _camera(T_camera_table)
    shape_rng, place_rng, sample_rng, noise_rng = _streams(int(seed), _SCENE_STREAM, len(categories))
    objs = [make_object(c, shape_rng) for c in categories]
    half = np.array(table_size, dtype=float) / 2
    if arrangement != "apart":
        poses = _place_touching(objs, place_rng, half, stacked=arrangement == "stacked")
        return _render_scene(
            categories, seed, objs, poses, half, view, voxel, noise, T_ct, baseline, sample_rng, noise_rng
        )
    # Footprints on a 5 mm grid over the table; objects keep one cell of clearance between them.
    cell = 0.005
    occupied = np.zeros((int(np.ceil(2 * half[0] / cell)), int(np.ceil(2 * half[1] / cell))), bool)
    poses: list[np.ndarray] = []
    for o in objs:
        footprint = _surface_samples(o.mesh, np.random.default_rng(0), 0.004)[0]
        radius = np.linalg.norm(footprint[:, :2], axis=1).max()
        limit = (max(half[0] - radius, 0.0), max(half[1] - radius, 0.0))
        for _ in range(300):
            T = _place(o, place_rng, limit)
            xy = footprint @ T[:3, :3].T[:, :2] + T[:2, 3]
            ij = np.floor((xy + half) / cell).astype(np.int64)
            ij = (ij[:, None] + _RING).reshape(-1, 2)
            inside = np.all((ij >= 0) & (ij < occupied.shape), axis=1)
            if inside.mean() > 0.98 and not occupied[ij[inside, 0], ij[inside, 1]].any():
                occupied[ij[inside, 0], ij[inside, 1]] = True
                poses.append(T)
                break
        else:
            raise ValueError(
                f"categories: cannot place {len(categories)} objects apart on a "
                f"{table_size[0]} x {table_size[1]} m table"
            )
    return _render_scene(categories, seed, objs, poses, half, view, voxel, noise, T_ct, baseline, sample_rng, noise_rng)


def _render_scene(
    categories, seed, objs, poses, half, view, voxel, noise, T_ct, baseline, sample_rng, noise_rng
) -> Scene:
    """The table and the placed objects seen by the sensor, with labels and the empty-table snapshot."""
    hx, hy = half
    table = _box([2 * hx, 2 * hy, 0.01], _pose(t=[0, 0, -0.005]))
    placed = [_transform(o.mesh, T) for o, T in zip(objs, poses)]
    tp, tn = _surface_samples(table, sample_rng, 0.003)  # flat: sparser samples fill 5 mm voxels
    top = tn[:, 2] > 0.5  # only the table top can be seen
    samples = [(tp[top], tn[top])] + [_surface_samples(m, sample_rng) for m in placed]
    pts = np.vstack([sp for sp, _ in samples])
    nrm = np.vstack([sn for _, sn in samples])
    labels = np.concatenate([np.full(len(sp), i - 1, dtype=np.int64) for i, (sp, _) in enumerate(samples)])
    target = np.zeros(3)
    views = _rig_views(T_ct, target, view, baseline)
    if view == "full":
        views = [(_look_at(target + 2 * (T[:3, 3] - target), target), 2 * FULL_VIEW_DISTANCE) for T, _ in views]
    eye = _face_eye(T_ct, view, baseline)
    cloud, normals, lab = _sense(_merge([table] + placed), pts, nrm, labels, views, T_ct, voxel, noise, noise_rng, eye)
    n_table = len(samples[0][0])
    background, _, _ = _sense(
        table, pts[:n_table], nrm[:n_table], labels[:n_table], views, T_ct, voxel, noise, noise_rng, eye
    )
    members = []
    for i, (c, o, T) in enumerate(zip(categories, objs, poses)):
        sel = lab == i
        members.append(
            TestObject(c, f"scene{seed}_{i:02d}_{c}", cloud[sel], normals[sel], T_ct @ T, T_ct, o.mesh, o.grasps)
        )
    return Scene(cloud, normals, lab, background, tuple(members), T_ct)
