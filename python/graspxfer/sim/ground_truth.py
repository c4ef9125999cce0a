"""Ground truth on meshes: ray casting and the antipodal check of a taught grasp.

Used to keep only the generator's grasps that close on their mesh; not the planner's quality stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .meshes import Mesh, _unit

__all__ = ["AntipodalCheck", "check_antipodal", "ray_cast"]


@dataclass(frozen=True, eq=False)
class AntipodalCheck:
    """Whether a grasp closes on a mesh from both sides and can be approached."""

    ok: bool  # both contacts found within the opening, inside the friction cone, approach clear
    contacts: np.ndarray  # (2, 3) contact points on the +y and -y pads (nan when missing)
    normal_angles: np.ndarray  # (2,) angle between each surface normal and the closing line, rad
    approach_clear: bool  # palm point outside the object and both finger paths free


def ray_cast(mesh: Mesh, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First hit of each ray with the mesh (Moller-Trumbore, vectorised).

    Returns
    -------
    t : (R,) distance along each (normalised) direction, inf when the ray misses.
    face : (R,) index of the face hit, -1 when the ray misses.
    """
    o = np.atleast_2d(np.asarray(origins, dtype=float))
    d = _unit(np.atleast_2d(np.asarray(directions, dtype=float)))
    if o.shape != d.shape or o.shape[1] != 3:
        raise ValueError(f"origins, directions: expected two (R, 3) arrays, got {o.shape} and {d.shape}")
    v = mesh.vertices[mesh.faces]
    v0, e1, e2 = v[:, 0], v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    t_best = np.full(len(o), np.inf)
    f_best = np.full(len(o), -1, dtype=np.int64)
    # Component-wise Moller-Trumbore on (rays, faces) arrays: much faster than np.cross on stacks.
    ax, ay, az = e1.T
    bx, by, bz = e2.T
    chunk = max(1, 300_000 // max(len(v0), 1))  # (rays x faces) pairs per pass, ~30 MB
    for s in range(0, len(o), chunk):
        dx, dy, dz = (d[s : s + chunk, i : i + 1] for i in range(3))
        sx, sy, sz = (o[s : s + chunk, i : i + 1] - v0[None, :, i] for i in range(3))
        px, py, pz = dy * bz - dz * by, dz * bx - dx * bz, dx * by - dy * bx
        det = px * ax + py * ay + pz * az
        ok = np.abs(det) > 1e-15
        inv = np.divide(1.0, det, out=np.zeros_like(det), where=ok)
        u = (sx * px + sy * py + sz * pz) * inv
        qx, qy, qz = sy * az - sz * ay, sz * ax - sx * az, sx * ay - sy * ax
        w = (dx * qx + dy * qy + dz * qz) * inv
        t = (bx * qx + by * qy + bz * qz) * inv
        # A little slack on the barycentric bounds so rays along a shared edge hit one side.
        hit = ok & (u >= -1e-9) & (w >= -1e-9) & (u + w <= 1 + 1e-9) & (t > 1e-9)
        t = np.where(hit, t, np.inf)
        idx = np.argmin(t, axis=1)
        tb = t[np.arange(len(idx)), idx]
        t_best[s : s + chunk] = tb
        f_best[s : s + chunk] = np.where(np.isfinite(tb), idx, -1)
    return t_best, f_best


# A point is outside a closed mesh when a ray from it escapes; axes and diagonals suffice here.
_ESCAPE_DIRS = _unit(
    np.array(
        [
            [1, 0, 0],
            [-1, 0, 0],
            [0, 1, 0],
            [0, -1, 0],
            [0, 0, 1],
            [0, 0, -1],
            [1, 1, 1],
            [-1, -1, 1],
            [1, -1, 1],
            [-1, 1, 1],
        ],
        dtype=float,
    )
)


# check_antipodal's defaults: m palm point behind the grasp centre, friction coefficient, m slack.
_PALM_DEPTH, _FRICTION, _TOL = 0.05, 0.5, 0.001


def check_antipodal(
    mesh: Mesh,
    pose: np.ndarray,
    width: float,
    *,
    palm_depth: float = _PALM_DEPTH,
    friction: float = _FRICTION,
    tol: float = _TOL,
) -> AntipodalCheck:
    """Check a grasp (T_mesh_grasp, opening width) against the mesh it is meant for.

    Each pad starts at width/2 from the centre along +-y and closes towards it: its first hit must
    be an outside surface reached before the centre, with the normal inside the friction cone
    (atan(friction)). The approach is clear when the palm point palm_depth back along -z is outside
    the object and the path of each pad from there to its start is free.
    """
    T = np.asarray(pose, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"pose: expected a (4, 4) array, got shape {T.shape}")
    if not (np.isfinite(width) and width > 0):
        raise ValueError(f"width: expected a positive finite opening, got {width}")
    return _check_many(mesh, T[None], np.array([float(width)]), palm_depth, friction, tol)[0]


def _check_many(
    mesh: Mesh,
    poses: np.ndarray,
    widths: np.ndarray,
    palm_depth: float = _PALM_DEPTH,
    friction: float = _FRICTION,
    tol: float = _TOL,
) -> list[AntipodalCheck]:
    """check_antipodal for many grasps with one ray cast."""
    g = len(poses)
    c, y, z = poses[:, :3, 3], poses[:, :3, 1], poses[:, :3, 2]
    h = widths / 2 + tol
    starts = np.stack([c + h[:, None] * y, c - h[:, None] * y], axis=1)  # (G, 2, 3)
    dirs = np.stack([-y, y], axis=1)
    palm = c - palm_depth * z
    origins = np.concatenate([starts, starts - palm_depth * z[:, None], palm[:, None]], axis=1)
    rays = np.concatenate([dirs, np.stack([z, z], axis=1), -z[:, None]], axis=1)
    t, f = ray_cast(mesh, origins.reshape(-1, 3), rays.reshape(-1, 3))
    t, f = t.reshape(g, -1), f.reshape(g, -1)
    # The palm is outside when a ray from it escapes: straight back first, then other directions.
    escapes = ~np.isfinite(t[:, 4])
    again = np.flatnonzero(~escapes)
    if len(again):
        ne = len(_ESCAPE_DIRS)
        te, _ = ray_cast(mesh, np.repeat(palm[again], ne, axis=0), np.tile(_ESCAPE_DIRS, (len(again), 1)))
        escapes[again] = np.any(~np.isfinite(te.reshape(len(again), ne)), axis=1)
    normals = mesh.face_normals
    out = []
    for k in range(g):
        contacts = np.full((2, 3), np.nan)
        angles = np.full(2, np.nan)
        grip = True
        for i in range(2):
            if f[k, i] < 0 or t[k, i] > h[k]:
                grip = False
                continue
            cosang = -(normals[f[k, i]] @ dirs[k, i])
            contacts[i] = starts[k, i] + t[k, i] * dirs[k, i]
            angles[i] = float(np.arccos(np.clip(cosang, -1, 1)))
            grip &= bool(cosang > 0 and angles[i] <= np.arctan(friction))
        approach = bool(np.all(t[k, 2:4] > palm_depth) and escapes[k])
        out.append(AntipodalCheck(bool(grip and approach), contacts, angles, approach))
    return out
