"""What the clearing's harness knows of the pile's true surfaces (sim.clearing, issue 29): points
spread over each mesh, the gripper's boxes reaching into a neighbour, and what lies between the
pads. Ground truth for judging an attempt, never seen by the planner."""

from __future__ import annotations

import numpy as np


def _faces(mesh) -> tuple:
    """The mesh's vertices, its faces' corners a, b, c and their areas."""
    v, f = np.asarray(mesh.vertices, float), np.asarray(mesh.faces)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return v, a, b, c, 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def _spread(a, b, c, area, n: int) -> np.ndarray:
    """`n` points spread over the faces by area (the same points every call)."""
    rng = np.random.default_rng(0)
    t = rng.choice(len(area), size=n, p=area / area.sum())
    r1, r2 = np.sqrt(rng.random(n)), rng.random(n)
    return (1 - r1)[:, None] * a[t] + (r1 * (1 - r2))[:, None] * b[t] + (r1 * r2)[:, None] * c[t]


def surface_points(mesh, n: int = 3000) -> np.ndarray:
    """The mesh's vertices and `n` points spread over its faces by area (object frame; the same
    points every call)."""
    v, a, b, c, area = _faces(mesh)
    return np.vstack([v, _spread(a, b, c, area, n)])


def area_samples(mesh, n: int = 3000) -> tuple:
    """`n` points spread over the mesh's faces by area (object frame, the same every call; the
    last `n` rows of ``surface_points``) and the area each stands for (m^2)."""
    _, a, b, c, area = _faces(mesh)
    return _spread(a, b, c, area, n), float(area.sum()) / n


def neighbour_hits(
    gripper, T_world_grasp: np.ndarray, width: float, clouds: dict, *, sweep: float = 0.0, depth: float = 0.002
) -> list:
    """Names of the objects (``clouds``: name -> (N, 3) world points on its surface) with a point
    more than `depth` (m) inside one of the gripper's boxes opened for `width` at `T_world_grasp`,
    each box lengthened by `sweep` (m) towards -z (the straight approach from that far back)."""
    hit = []
    boxes = [
        (np.asarray(T_world_grasp) @ np.asarray(b.T_grasp_box), 0.5 * np.asarray(b.size) - depth)
        for b in gripper.boxes(float(width), float(sweep))
    ]
    for name, pts in clouds.items():
        for T, half in boxes:
            if (half <= 0).any():
                continue
            local = (pts - T[:3, 3]) @ T[:3, :3]
            if (np.abs(local) < half).all(axis=1).any():
                hit.append(name)
                break
    return hit


def between_fingers(gripper, T_world_grasp: np.ndarray, width: float, samples: dict) -> dict:
    """The surface area (m^2) of each object between the pads opened for `width` at
    `T_world_grasp`: within the pads' width across them (grasp x), inside the opening (y), along
    the pads from their tips back (z from finger_tip - finger_length to finger_tip). `samples`:
    key -> (world points spread by area, the area each stands for), ``area_samples``. Keys with
    none between the pads are left out."""
    T = np.asarray(T_world_grasp, float)
    half = np.array([0.5 * gripper.finger_width, 0.5 * float(width)])
    z0, z1 = gripper.finger_tip - gripper.finger_length, gripper.finger_tip
    out = {}
    for key, (pts, each) in samples.items():
        local = (np.asarray(pts, float) - T[:3, 3]) @ T[:3, :3]
        inside = (np.abs(local[:, :2]) < half).all(axis=1) & (local[:, 2] > z0) & (local[:, 2] < z1)
        if inside.any():
            out[key] = float(inside.sum()) * float(each)
    return out
