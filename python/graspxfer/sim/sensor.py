"""The simulated sensor: a calibrated stereo rig over a table, its 5 mm voxel grid and its noise.

It is not a pipeline stage: the planner consumes these clouds exactly as it consumes real ones.
The camera frame is the OpenCV optical frame (x right, y down, z forward) of the left camera of
the stereo pair; the table frame is that of graspxfer.sim.objects.

Views: ``"full"`` (the default) is the union of what 10 viewpoints on the upper hemisphere around
the object see, as a stereo rig moved around it would: everything but the table-contact side and
the surfaces hidden inside or under other parts. ``"stereo"`` is the union of the two cameras of
one pair (``baseline`` apart along the camera x axis); ``"partial"`` is the left camera alone.

Sensor model: dense surface samples (2 mm) are tested against a z-buffer of the mesh rasterised
from each viewpoint (2 mm pixels, exact hidden-surface removal up to half a pixel at occluding
edges, grazing surfaces beyond ~87 degrees dropped); the visible samples are reduced to a voxel grid
(centroid per voxel, then a point is dropped when another lies within voxel/2, so no two points
are closer than voxel/2) and get isotropic Gaussian noise. Normals are the mesh's outward normals
averaged per voxel; in "partial" and "stereo" they are turned towards the camera.
"""

from __future__ import annotations

from typing import Literal, Optional

import numpy as np

from .._poses import checked_pose as _checked_pose
from .meshes import Mesh, RngLike, _inv, _look_at, _pose, _rng, _transform

VIEWS: tuple[str, ...] = ("full", "stereo", "partial")
View = Literal["full", "stereo", "partial"]

SAMPLE_SPACING = 0.002  # m, dense surface samples before visibility; well under the voxel size
PIXEL_FOOTPRINT = 0.002  # m, z-buffer pixel size at the viewing distance
FULL_VIEW_DISTANCE = 0.6  # m, distance of the "full" viewpoints from the object

__all__ = ["VIEWS", "View", "default_T_camera_table", "sense_mesh"]


def default_T_camera_table() -> np.ndarray:
    """The default left-camera pose: 0.6 m above the table, 0.3 m back, looking at the origin."""
    return _inv(_look_at(np.array([0.0, -0.3, 0.6]), np.zeros(3)))


def _surface_samples(
    mesh: Mesh, rng: np.random.Generator, spacing: float = SAMPLE_SPACING
) -> tuple[np.ndarray, np.ndarray]:
    v = mesh.vertices[mesh.faces]
    cr = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    area2 = np.linalg.norm(cr, axis=1)
    counts = np.floor(0.5 * area2 / spacing**2 + rng.random(len(area2))).astype(np.int64)
    fid = np.repeat(np.arange(len(area2)), counts)
    r1 = np.sqrt(rng.random(len(fid)))[:, None]
    r2 = rng.random(len(fid))[:, None]
    vf = v[fid]
    pts = (1 - r1) * vf[:, 0] + r1 * (1 - r2) * vf[:, 1] + r1 * r2 * vf[:, 2]
    nrm = cr[fid] / area2[fid, None]
    return pts, nrm


def _triangle_pixels(
    tx: np.ndarray, ty: np.ndarray, size: Optional[tuple[int, int]] = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pixels whose centres (ix + 0.5, iy + 0.5) lie inside each triangle, given its corners'
    pixel coordinates (tx, ty: (F, 3)): (triangle, ix, iy) per such pixel. size = (width, height)
    keeps the pixels of that image only."""
    lo_x, hi_x = np.ceil(tx.min(axis=1) - 0.5), np.floor(tx.max(axis=1) - 0.5)
    lo_y, hi_y = np.ceil(ty.min(axis=1) - 0.5), np.floor(ty.max(axis=1) - 0.5)
    if size is not None:
        lo_x, hi_x = np.maximum(lo_x, 0), np.minimum(hi_x, size[0] - 1)
        lo_y, hi_y = np.maximum(lo_y, 0), np.minimum(hi_y, size[1] - 1)
    lo_x, hi_x, lo_y, hi_y = (a.astype(np.int64) for a in (lo_x, hi_x, lo_y, hi_y))
    w, h = np.maximum(hi_x - lo_x + 1, 0), np.maximum(hi_y - lo_y + 1, 0)
    count = w * h
    tri = np.repeat(np.arange(len(tx)), count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    ix = lo_x[tri] + k % w[tri]
    iy = lo_y[tri] + k // w[tri]
    cx, cy = ix + 0.5, iy + 0.5
    ax, ay = tx[tri, 0], ty[tri, 0]
    bx, by = tx[tri, 1], ty[tri, 1]
    qx, qy = tx[tri, 2], ty[tri, 2]
    area = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax)
    e0 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    e1 = (qx - bx) * (cy - by) - (qy - by) * (cx - bx)
    e2 = (ax - qx) * (cy - qy) - (ay - qy) * (cx - qx)
    sgn = np.sign(area)
    eps = 1e-9 * np.abs(area)
    inside = (np.abs(area) > 1e-12) & (e0 * sgn >= -eps) & (e1 * sgn >= -eps) & (e2 * sgn >= -eps)
    return tri[inside], ix[inside], iy[inside]


def _zbuffer(vc: np.ndarray, faces: np.ndarray, ang: float) -> tuple[np.ndarray, np.ndarray]:
    """Rasterise a mesh given in a view's optical frame: nearest depth at every pixel centre.

    Pixels are ang radians wide; pixel (i, j) covers x/z in [i, i+1) * ang. Returns the depth image
    (inf where nothing is seen) and the pixel index of its corner [i0, j0].
    """
    z = np.maximum(vc[:, 2], 1e-6)
    px, py = vc[:, 0] / z / ang, vc[:, 1] / z / ang
    i0 = int(np.floor(px.min())) - 1
    j0 = int(np.floor(py.min())) - 1
    W = int(np.floor(px.max())) - i0 + 2
    H = int(np.floor(py.max())) - j0 + 2
    tri, ix, iy = _triangle_pixels(px[faces] - i0, py[faces] - j0)
    cx, cy = ix + 0.5, iy + 0.5
    # Exact depth where the pixel-centre ray meets the triangle's plane.
    v = vc[faces]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    nd = np.einsum("ij,ij->i", n, v[:, 0])
    denom = n[tri, 0] * (cx + i0) * ang + n[tri, 1] * (cy + j0) * ang + n[tri, 2]
    ok = np.abs(denom) > 1e-12
    depth = nd[tri[ok]] / denom[ok]
    zb = np.full(H * W, np.inf)
    np.minimum.at(zb, iy[ok] * W + ix[ok], np.where(depth > 0, depth, np.inf))
    return zb.reshape(H, W), np.array([i0, j0])


def _visible(
    points: np.ndarray,
    normals: np.ndarray,
    mesh: Mesh,
    face_planes: np.ndarray,
    T_table_view: np.ndarray,
    distance: float,
) -> np.ndarray:
    """Samples seen by a pinhole view: front-facing and not behind the mesh's z-buffer.

    face_planes is (F, 4): unit face normal n and n . v0 for every face of mesh.
    """
    R, eye = T_table_view[:3, :3], T_table_view[:3, 3]
    ang = PIXEL_FOOTPRINT / distance
    # Only front faces can be nearest on a closed mesh; culling the rest halves the raster work.
    front_faces = mesh.faces[face_planes[:, :3] @ eye > face_planes[:, 3]]
    zb, (i0, j0) = _zbuffer((mesh.vertices - eye) @ R, front_faces, ang)
    d = points - eye
    local = d @ R
    depth = np.maximum(local[:, 2], 1e-9)
    cos = -np.einsum("ij,ij->i", normals, d) / np.sqrt(np.einsum("ij,ij->i", d, d))
    ix = np.floor(local[:, 0] / depth / ang).astype(np.int64) - i0
    iy = np.floor(local[:, 1] / depth / ang).astype(np.int64) - j0
    inside = (ix >= 0) & (ix < zb.shape[1]) & (iy >= 0) & (iy < zb.shape[0])
    ref = np.full(len(points), np.inf)
    ref[inside] = zb[iy[inside], ix[inside]]
    # The buffer holds depths at pixel centres while a sample sits anywhere in its pixel: compare
    # the buffer with the depth at which the pixel-centre ray meets the sample's own tangent plane.
    ray = np.c_[(ix + i0 + 0.5) * ang, (iy + j0 + 0.5) * ang, np.ones(len(points))]
    nv = normals @ R
    den = np.einsum("ij,ij->i", nv, ray)
    steep = np.abs(den) > 0.25 * np.sqrt(np.einsum("ij,ij->i", ray, ray))
    own = np.where(steep, np.einsum("ij,ij->i", nv, local) / np.where(steep, den, 1.0), depth)
    tol = np.where(steep, 0.0005 + 0.25 * ang * depth, 0.001 + 2.0 * ang * depth)
    return (cos > 0.05) & (local[:, 2] > 0) & (own <= ref + tol)


def _full_views(target: np.ndarray) -> list[tuple[np.ndarray, float]]:
    views = []
    for elev, count, offset in ((np.deg2rad(30), 6, 0.0), (np.deg2rad(60), 3, np.pi / 3), (np.pi / 2, 1, 0.0)):
        for k in range(count):
            az = offset + 2 * np.pi * k / count
            dirv = np.array([np.cos(elev) * np.cos(az), np.cos(elev) * np.sin(az), np.sin(elev)])
            views.append((_look_at(target + FULL_VIEW_DISTANCE * dirv, target), FULL_VIEW_DISTANCE))
    return views


def _rig_views(
    T_camera_table: np.ndarray, target: np.ndarray, view: str, baseline: float
) -> list[tuple[np.ndarray, float]]:
    if view == "full":
        return _full_views(target)
    T_table_left = _inv(T_camera_table)
    cams = [T_table_left]
    if view == "stereo":
        cams.append(T_table_left @ _pose(t=[baseline, 0, 0]))
    return [(T, float(max((target - T[:3, 3]) @ T[:3, 2], 0.05))) for T in cams]


def _voxelize(
    p: np.ndarray, n: np.ndarray, labels: np.ndarray, voxel: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if len(p) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64)
    k = np.floor(p / voxel).astype(np.int64)
    k -= k.min(axis=0)
    dims = k.max(axis=0) + 1
    lin = (k[:, 0] * dims[1] + k[:, 1]) * dims[2] + k[:, 2]
    _, inv, counts = np.unique(lin, return_inverse=True, return_counts=True)
    m = len(counts)
    cloud = np.stack([np.bincount(inv, p[:, i], m) for i in range(3)], axis=1) / counts[:, None]
    nsum = np.stack([np.bincount(inv, n[:, i], m) for i in range(3)], axis=1)
    mean_len = np.linalg.norm(nsum, axis=1) / counts
    normals = nsum / np.maximum(np.linalg.norm(nsum, axis=1, keepdims=True), 1e-300)
    weak = mean_len < 0.3
    if weak.any():
        # Opposite sides of a thin wall in one voxel: take the dominant axis, majority sign.
        sel = weak[inv]
        tens = np.zeros((m, 3, 3))
        np.add.at(tens, inv[sel], n[sel, :, None] * n[sel, None, :])
        axis = np.zeros((m, 3))
        axis[weak] = np.linalg.eigh(tens[weak])[1][:, :, 2]
        votes = np.bincount(inv[sel], np.sign(np.einsum("ij,ij->i", n[sel], axis[inv[sel]])), m)
        normals[weak] = axis[weak] * np.where(votes[weak] < 0, -1.0, 1.0)[:, None]
    # Majority label per voxel.
    nl = labels.max() + 2
    pair, pc = np.unique(inv * nl + (labels + 1), return_counts=True)
    vox, lab = pair // nl, pair % nl - 1
    order = np.lexsort((-pc, vox))
    first = np.r_[True, vox[order][1:] != vox[order][:-1]]
    out_labels = np.empty(m, dtype=np.int64)
    out_labels[vox[order][first]] = lab[order][first]
    # Centroids of neighbouring voxels can nearly touch where the surface cuts a voxel corner; drop
    # a point when one earlier in voxel order lies within voxel/2, for a sensor-like even spacing.
    keys = np.unique(lin)
    drop = np.zeros(m, dtype=bool)
    for ox, oy, oz in ((a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)):
        delta = (ox * dims[1] + oy) * dims[2] + oz
        if delta >= 0:
            continue
        j = np.searchsorted(keys, keys + delta)
        j = np.minimum(j, m - 1)
        hit = keys[j] == keys + delta
        close = hit & (np.einsum("ij,ij->i", cloud[j] - cloud, cloud[j] - cloud) < (voxel / 2) ** 2)
        drop |= close
    keep = ~drop
    return cloud[keep], normals[keep], out_labels[keep]


def _sense(
    mesh: Mesh,
    points: np.ndarray,
    normals: np.ndarray,
    labels: np.ndarray,
    views: list[tuple[np.ndarray, float]],
    T_out_table: np.ndarray,
    voxel: float,
    noise: float,
    noise_rng: np.random.Generator,
    face_eye: Optional[np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Visible samples of the views -> output frame -> voxel grid -> noise."""
    vis = np.zeros(len(points), dtype=bool)
    fn = mesh.face_normals
    planes = np.c_[fn, np.einsum("ij,ij->i", fn, mesh.vertices[mesh.faces[:, 0]])]
    for T_view, dist in views:
        vis |= _visible(points, normals, mesh, planes, T_view, dist)
    R, t = T_out_table[:3, :3], T_out_table[:3, 3]
    cloud, nrm, lab = _voxelize(points[vis] @ R.T + t, normals[vis] @ R.T, labels[vis], voxel)
    if face_eye is not None:
        eye = R @ face_eye + t
        flip = np.einsum("ij,ij->i", nrm, eye - cloud) < 0
        nrm[flip] *= -1
    if noise > 0:
        cloud = cloud + noise_rng.normal(0.0, noise, cloud.shape)
    return cloud, nrm, lab


def _check_sensor_args(view: str, voxel: float, noise: float) -> None:
    if view not in VIEWS:
        raise ValueError(f"view: expected one of {VIEWS}, got {view!r}")
    if not (np.isfinite(voxel) and voxel > 0):
        raise ValueError(f"voxel: expected a positive voxel size in metres, got {voxel}")
    if not (np.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise: expected a non-negative standard deviation in metres, got {noise}")


def _camera(T_camera_table: Optional[np.ndarray]) -> np.ndarray:
    if T_camera_table is None:
        return default_T_camera_table()
    # A camera pose that is not rigid (a scale, a reflection, NaN) would render a silently wrong scene.
    # Checked only: the pose is used as given (the check's re-orthonormalised copy differs in the last bit).
    _checked_pose(T_camera_table, "T_camera_table")
    return np.asarray(T_camera_table, dtype=float)


def _face_eye(T_camera_table: np.ndarray, view: str, baseline: float) -> Optional[np.ndarray]:
    if view == "full":
        return None
    T = _inv(T_camera_table)
    return T[:3, 3] + (0.5 * baseline * T[:3, 0] if view == "stereo" else 0.0)


def _sense_alone(
    placed: Mesh,
    T_camera_table: np.ndarray,
    T_out_table: np.ndarray,
    view: str,
    voxel: float,
    noise: float,
    baseline: float,
    sample_rng: np.random.Generator,
    noise_rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Cloud and normals (frame T_out_table) of one mesh alone on the table (`placed`, table frame):
    surface samples from sample_rng, the rig's views (camera T_camera_table) aimed at the middle of
    its bounding box, noise from noise_rng. sense_mesh, make_template and make_test_object."""
    pts, nrm = _surface_samples(placed, sample_rng)
    target = 0.5 * (placed.vertices.min(axis=0) + placed.vertices.max(axis=0))
    cloud, normals, _ = _sense(
        placed,
        pts,
        nrm,
        np.zeros(len(pts), dtype=np.int64),
        _rig_views(T_camera_table, target, view, baseline),
        T_out_table,
        voxel,
        noise,
        noise_rng,
        _face_eye(T_camera_table, view, baseline),
    )
    return cloud, normals


def sense_mesh(
    mesh: Mesh,
    T_table_mesh: np.ndarray,
    *,
    view: View = "full",
    voxel: float = 0.005,
    noise: float = 0.001,
    seed: RngLike = 0,
    T_camera_table: Optional[np.ndarray] = None,
    baseline: float = 0.12,
) -> tuple[np.ndarray, np.ndarray]:
    """The cloud and normals (camera frame) the simulated sensor gives of a mesh on the table.

    Normals are outward surface normals averaged per voxel; for "partial" and "stereo" they are
    turned to face the camera (the midpoint of the pair).
    """
    _check_sensor_args(view, voxel, noise)
    T_ct = _camera(T_camera_table)
    ss = np.random.SeedSequence(_rng(seed).integers(2**63))
    sample_rng, noise_rng = (np.random.default_rng(s) for s in ss.spawn(2))
    return _sense_alone(_transform(mesh, T_table_mesh), T_ct, T_ct, view, voxel, noise, baseline, sample_rng, noise_rng)
