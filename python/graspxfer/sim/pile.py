"""Piles made by physics, with ground truth: ``pile_scene`` drops meshes onto a table (or into a
bin) in MuJoCo, lets them settle, and renders what a depth camera above sees: an organised depth
image, a colour image and a per-pixel object label.

The sensor model is a structured-light camera's: depth noise growing with the square of the
range, no return where the surface is seen at a grazing angle, and lost pixels on the far side of
depth edges (the projector's shadow) with a fixed probability. Everything is deterministic per
seed (MuJoCo's step is deterministic for one model and one build).

>>> from graspxfer import sim
>>> pile = sim.pile_scene(sim.pile_meshes(), n=10, seed=0)          # doctest: +SKIP
>>> pile.points().shape, pile.labels.max(), [o.name for o in pile.objects][:3]   # doctest: +SKIP

The physics needs the ``sim`` extra (MuJoCo); the meshes are cut into convex pieces by
``decompose`` (the fast grid method by default) and cached.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .decompose import DecompositionOptions, decompose
from .sensor import _triangle_pixels

__all__ = ["PileObject", "PileScene", "pile_meshes", "pile_scene", "render_depth"]

_TABLE_RGB = np.array([0.55, 0.52, 0.48])


@dataclass
class PileObject:
    """One object of a pile: its mesh (object frame, metres), settled pose and colour."""

    name: str
    mesh: object  #: graspxfer.io.Mesh (or anything with .vertices and .faces), object frame
    T_world_object: np.ndarray  #: (4, 4) settled pose; the table top is world z = 0
    color: np.ndarray  #: (3,) RGB in [0, 1]
    label: int  #: its value in PileScene.labels (1, 2, ...)


@dataclass
class PileScene:
    """What the camera saw of a settled pile, and the truth behind it.

    Images are (height, width), row-major; the camera frame is the optical one (x right, y down,
    z forward). ``depth`` is the z of each pixel's point in metres, NaN where the sensor gave no
    return; ``labels`` is the object seen at each pixel (PileObject.label; 0 for the table, the
    bin and the background), defined at every pixel, returned or not."""

    depth: np.ndarray  #: (H, W) float64, metres, NaN: no return
    rgb: np.ndarray  #: (H, W, 3) uint8
    labels: np.ndarray  #: (H, W) int32
    K: np.ndarray  #: (3, 3) pinhole intrinsics
    T_world_camera: np.ndarray  #: (4, 4)
    objects: list[PileObject] = field(default_factory=list)
    dropped: list[str] = field(default_factory=list)  #: meshes that fell off the table (not in objects)

    def points(self) -> np.ndarray:
        """(H * W, 3) points in the camera frame, NaN rows where there is no return (organised)."""
        h, w = self.depth.shape
        u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        z = self.depth
        x = (u - self.K[0, 2]) / self.K[0, 0] * z
        y = (v - self.K[1, 2]) / self.K[1, 1] * z
        return np.ascontiguousarray(np.stack([x, y, z], axis=-1).reshape(-1, 3))

    def colors(self) -> np.ndarray:
        """(H * W, 3) uint8 colours, row-major like points()."""
        return np.ascontiguousarray(self.rgb.reshape(-1, 3))

    def label_array(self) -> np.ndarray:
        """(H * W,) labels, row-major like points()."""
        return self.labels.reshape(-1)

    @property
    def T_camera_world(self) -> np.ndarray:
        return np.linalg.inv(self.T_world_camera)


def _arrays(mesh) -> tuple[np.ndarray, np.ndarray]:
    from .grasp import _mesh_arrays

    return _mesh_arrays(mesh)


def pile_meshes(real: Optional[str] = None) -> list[tuple[str, object]]:
    """The default meshes to pile: two random members of each demo category (numpy only), and,
    when `real` names a folder (../shared/data/real, say), every .obj/.ply under its objects/ and
    untaught/ folders, read by graspxfer.io.read_mesh (millimetre meshes scaled to metres)."""
    from pathlib import Path

    from .objects import CATEGORIES, make_object

    out: list[tuple[str, object]] = []
    for c in CATEGORIES:
        for k in range(2):
            out.append((f"{c}_{k}", make_object(c, np.random.default_rng([17, k, CATEGORIES.index(c)])).mesh))
    if real is not None:
        from .. import io

        root = Path(real)
        files = sorted(
            p
            for sub in ("objects", "untaught")
            for p in (root / sub).rglob("*")
            if p.suffix in (".obj", ".ply") and not p.name.endswith("_points_m.ply")
        )
        for p in files:
            m = io.read_mesh(str(p))
            v = np.asarray(m.vertices, float)
            if np.ptp(v, axis=0).max() > 2.0:  # millimetres
                m = io.Mesh(v * 0.001, np.asarray(m.faces))
            out.append((p.stem, m))
    return out


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _hsv(h: float, s: float, v: float) -> np.ndarray:
    i = int(h * 6.0) % 6
    f = h * 6.0 - int(h * 6.0)
    p, q, t = v * (1 - s), v * (1 - f * s), v * (1 - (1 - f) * s)
    return np.array([(v, t, p), (q, v, p), (p, v, t), (p, q, v), (t, p, v), (v, p, q)][i])


def _pile_xml(
    model: str, bodies: Sequence[tuple[list[np.ndarray], float, str]], friction: float, bin_size=None, wall: float = 0.0
) -> str:
    """The MJCF of a pile's physics (pile_scene's settling, clearing's resettle): one free body
    ``o<k>`` per (convex pieces, mass, placement attributes such as ``pos="x y z"``) in `bodies`,
    its inertia from the pieces (``mass_properties``) and each piece a mesh geom; the 4 x 4 m
    table box (top at z = 0) and, with `bin_size` (x, y), the bin's walls `wall` high; the pile's
    contact settings, timestep and `friction`."""
    from .cell import _f, mass_properties

    fr = f"{friction!r} 0.02 0.002"
    assets, body_xml = [], []
    for k, (parts, mass, placement) in enumerate(bodies):
        com, inertia = mass_properties(parts, 0.0, mass)
        I = inertia  # noqa: E741
        geoms = []
        for i, p in enumerate(parts):
            assets.append(f'    <mesh name="o{k}p{i}" vertex="{_f(p)}"/>')
            geoms.append(f'      <geom type="mesh" mesh="o{k}p{i}" condim="6" friction="{fr}"/>')
        body_xml.append(
            f'    <body name="o{k}" {placement}>\n      <freejoint/>\n'
            f'      <inertial pos="{_f(com)}" mass="{mass!r}" '
            f'fullinertia="{_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])}"/>\n'
            + "\n".join(geoms)
            + "\n    </body>"
        )
    walls = ""
    if bin_size is not None:
        hx, hy = 0.5 * bin_size[0], 0.5 * bin_size[1]
        t = 0.005
        for name, pos, size in (
            ("wx0", (-hx - t, 0, 0.5 * wall), (t, hy + 2 * t, 0.5 * wall)),
            ("wx1", (hx + t, 0, 0.5 * wall), (t, hy + 2 * t, 0.5 * wall)),
            ("wy0", (0, -hy - t, 0.5 * wall), (hx, t, 0.5 * wall)),
            ("wy1", (0, hy + t, 0.5 * wall), (hx, t, 0.5 * wall)),
        ):
            walls += (
                f'\n    <geom name="{name}" type="box" pos="{_f(pos)}" size="{_f(size)}" condim="6" friction="{fr}"/>'
            )
    return f"""<mujoco model="{model}">
  <option timestep="0.002" cone="elliptic" integrator="implicitfast"/>
  <default><geom solref="0.004 1" solimp="0.95 0.99 0.001"/></default>
  <asset>
{chr(10).join(assets)}
  </asset>
  <worldbody>
    <geom name="table" type="box" size="2 2 0.025" pos="0 0 -0.025" condim="6" friction="{fr}"/>{walls}
{chr(10).join(body_xml)}
  </worldbody>
</mujoco>"""


def _settle(
    pieces: list[list[np.ndarray]],
    masses: list[float],
    radii: list[float],
    rotations: list[np.ndarray],
    xy: np.ndarray,
    bin_size,
    wall: float,
    friction: float,
    seconds: float,
) -> list[np.ndarray]:
    """Drops the bodies one at a time, each just above what has settled under it, and returns
    their poses at rest. A body not yet dropped is parked far off and held still."""
    from .grasp import _require_mujoco

    mujoco = _require_mujoco()
    placements = [f'pos="{10.0 + k!r} 0 5"' for k in range(len(pieces))]
    xml = _pile_xml("graspxfer_pile", list(zip(pieces, masses, placements)), friction, bin_size, wall)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    n = len(pieces)
    qadr = [int(model.jnt_qposadr[model.body_jntadr[model.body(f"o{k}").id]]) for k in range(n)]
    vadr = [int(model.jnt_dofadr[model.body_jntadr[model.body(f"o{k}").id]]) for k in range(n)]
    parked = [np.array([10.0 + 3.0 * k, 0.0, 5.0, 1.0, 0.0, 0.0, 0.0]) for k in range(n)]
    per_drop = max(int(round(0.35 / model.opt.timestep)), 1)
    settle = int(round(seconds / model.opt.timestep))

    def hold(first: int) -> None:
        for k in range(first, n):
            data.qpos[qadr[k] : qadr[k] + 7] = parked[k]
            data.qvel[vadr[k] : vadr[k] + 6] = 0.0

    for k in range(n):
        # Just above whatever settled below this drop point (released bodies within reach).
        top = 0.0
        for j in range(k):
            p = data.qpos[qadr[j] : qadr[j] + 3]
            if np.linalg.norm(p[:2] - xy[k]) < radii[j] + radii[k]:
                top = max(top, p[2] + radii[j])
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, rotations[k].reshape(-1))
        data.qpos[qadr[k] : qadr[k] + 7] = np.r_[xy[k], top + radii[k] + 0.005, q]
        data.qvel[vadr[k] : vadr[k] + 6] = 0.0
        for _ in range(per_drop):
            hold(k + 1)
            mujoco.mj_step(model, data)
    for s in range(2 * settle):
        mujoco.mj_step(model, data)
        if s >= settle // 4 and s % 25 == 0 and np.abs(data.qvel).max() < 0.01:
            break
    out = []
    for k in range(n):
        q = data.qpos[qadr[k] : qadr[k] + 7]
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, q[3:7])
        T = np.eye(4)
        T[:3, :3] = R.reshape(3, 3)
        T[:3, 3] = q[:3]
        out.append(T)
    return out


def render_depth(
    meshes: Sequence[tuple[np.ndarray, np.ndarray]],
    K: np.ndarray,
    width: int,
    height: int,
    T_camera_world: np.ndarray,
    planes: Sequence[tuple[np.ndarray, float]] = (),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rasterises triangle meshes (world frame; (vertices, faces) pairs) into a pinhole camera.

    Returns the depth image (z, inf where nothing is seen), the index of the mesh seen at each
    pixel (-1: none; len(meshes) + j: plane j) and each pixel's unit surface normal in the camera
    frame. `planes` are infinite planes (n, d) with n . x = d in the world frame (the table)."""
    R, t = T_camera_world[:3, :3], T_camera_world[:3, 3]
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    n_pix = width * height
    cand_pix, cand_depth, cand_owner, cand_normal = [], [], [], []
    for m, (v, f) in enumerate(meshes):
        vc = v @ R.T + t
        front = vc[:, 2] > 1e-3
        f = f[front[f].all(axis=1)]
        if len(f) == 0:
            continue
        z = vc[:, 2]
        px = fx * vc[:, 0] / np.maximum(z, 1e-6) + cx
        py = fy * vc[:, 1] / np.maximum(z, 1e-6) + cy
        tri, ix, iy = _triangle_pixels(px[f], py[f], (width, height))
        if len(tri) == 0:
            continue
        ux, uy = ix + 0.5, iy + 0.5
        tv = vc[f]
        nrm = np.cross(tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0])
        nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
        nd = np.einsum("ij,ij->i", nrm, tv[:, 0])
        ray = np.stack([(ux - cx) / fx, (uy - cy) / fy, np.ones(len(ux))], axis=1)
        den = np.einsum("ij,ij->i", nrm[tri], ray)
        ok = np.abs(den) > 1e-12
        depth = np.where(ok, nd[tri] / np.where(ok, den, 1.0), np.inf)
        ok &= depth > 1e-3
        cand_pix.append(iy[ok] * width + ix[ok])
        cand_depth.append(depth[ok])
        cand_owner.append(np.full(int(ok.sum()), m))
        nn = nrm[tri[ok]]
        # Facing the camera: the side the ray sees.
        flip = np.einsum("ij,ij->i", nn, ray[ok]) > 0
        nn[flip] *= -1
        cand_normal.append(nn)
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    rays = np.stack([(u.ravel() - cx) / fx, (v.ravel() - cy) / fy, np.ones(n_pix)], axis=1)
    for j, (n, d) in enumerate(planes):
        nc = R @ np.asarray(n, float)
        dc = float(d) + nc @ t  # n_c . x_c = d + n_c . t
        den = rays @ nc
        ok = np.abs(den) > 1e-12
        depth = np.where(ok, dc / np.where(ok, den, 1.0), np.inf)
        ok &= depth > 1e-3
        cand_pix.append(np.nonzero(ok)[0])
        cand_depth.append(depth[ok])
        cand_owner.append(np.full(int(ok.sum()), len(meshes) + j))
        nn = np.tile(nc if dc < 0 else -nc, (int(ok.sum()), 1))
        cand_normal.append(nn)
    zb = np.full(n_pix, np.inf)
    owner = np.full(n_pix, -1, dtype=np.int64)
    normal = np.zeros((n_pix, 3))
    if cand_pix:
        pix = np.concatenate(cand_pix)
        dep = np.concatenate(cand_depth)
        own = np.concatenate(cand_owner)
        nrm = np.concatenate(cand_normal)
        order = np.lexsort((dep, pix))
        pix, dep, own, nrm = pix[order], dep[order], own[order], nrm[order]
        first = np.r_[True, pix[1:] != pix[:-1]]
        zb[pix[first]] = dep[first]
        owner[pix[first]] = own[first]
        normal[pix[first]] = nrm[first]
    return zb.reshape(height, width), owner.reshape(height, width), normal.reshape(height, width, 3)


def _look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """T_world_camera of an optical camera (z forward, y down) at `eye` looking at `target`."""
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T


def _sensor_depth(zb, normal, K, rng, noise, grazing, edge_jump, edge_dropout) -> np.ndarray:
    """The z-buffer `zb` as the structured-light sensor returns it (NaN: no return): no return where
    the surface is seen at a grazing angle (|cos| below `grazing`), pixels on the far side of a depth
    jump (the projector's shadow) lost with probability `edge_dropout`, and range noise growing with
    the square of the range. Draws from `rng` (the shadow, then the noise)."""
    h, w = zb.shape
    u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    ray = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1)
    ray /= np.linalg.norm(ray, axis=-1, keepdims=True)
    cos = np.abs(np.einsum("ijk,ijk->ij", ray, normal))
    valid = np.isfinite(zb) & (cos >= grazing)
    far = np.zeros_like(valid)
    d = np.where(np.isfinite(zb), zb, 1e3)
    for axis in (0, 1):
        for step in (1, -1):
            jump = (d - np.roll(d, step, axis=axis)) > edge_jump + 0.02 * d
            edge = 0 if step == 1 else -1
            if axis == 0:
                jump[edge, :] = False
            else:
                jump[:, edge] = False
            far |= jump
    valid &= ~(far & (rng.random(far.shape) < edge_dropout))
    return np.where(valid, zb + rng.normal(size=zb.shape) * noise * zb * zb, np.nan)


def _colour_image(labels, colour_of_label, normal, T_world_camera, rng) -> np.ndarray:
    """The colour image: each label's colour (the table's for 0) shaded by a light from above the
    camera's left, with 3 of 255 of noise drawn from `rng`."""
    base = np.where(labels[..., None] > 0, np.asarray(colour_of_label)[labels], _TABLE_RGB)
    light = np.array([0.3, -0.4, -1.0])
    light = light / np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(-((normal @ np.asarray(T_world_camera)[:3, :3].T) @ light), 0.0, 1.0)
    return np.clip(255.0 * base * shade[..., None] + rng.normal(size=base.shape) * 3.0, 0, 255).astype(np.uint8)


def pile_scene(
    meshes: Sequence,
    n: int = 10,
    seed: int = 0,
    *,
    area: tuple[float, float] = (0.24, 0.24),
    bin: bool = False,
    bin_wall: float = 0.08,
    scale: tuple[float, float] = (0.85, 1.15),
    width: int = 640,
    height: int = 480,
    focal: float = 525.0,
    T_world_camera: Optional[np.ndarray] = None,
    noise: float = 0.0015,
    grazing: float = 0.12,
    edge_jump: float = 0.01,
    edge_dropout: float = 0.5,
    density: float = 400.0,
    friction: float = 0.8,
    settle_seconds: float = 2.5,
) -> PileScene:
    """Drops `n` meshes (drawn from `meshes` with replacement when n exceeds them) over `area`
    (x, y extent at the table's middle, m), lets them settle and renders a camera above.

    meshes: meshes (.vertices, .faces; metres, object frame) or (name, mesh) pairs; each draw is
    scaled by a factor uniform in `scale`, turned at random and given a random colour.
    bin: walls `bin_wall` high round `area` (a bin) instead of an open table.
    T_world_camera: the camera (optical frame); default 0.7 m above the pile, tilted 20 degrees.
    noise: depth standard deviation at 1 m (grows with the square of the range); grazing: no
    return where |cos| of the angle between the ray and the surface is below this; edge_dropout:
    the probability that a pixel on the far side of a depth jump over edge_jump (m) is lost.
    density: kg/m^3 of the objects (their convex pieces' volume); friction: MuJoCo's sliding friction.
    Deterministic per seed."""
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: expected a positive number of objects, got {n!r}")
    items = [
        (m if isinstance(m, tuple) and len(m) == 2 and isinstance(m[0], str) else (f"mesh{i}", m))
        for i, m in enumerate(meshes)
    ]
    if not items:
        raise ValueError("meshes: expected at least one mesh")
    if not (len(area) == 2 and all(np.isfinite(a) and 0.02 <= a <= 2.0 for a in area)):
        raise ValueError(f"area: expected two extents in [0.02, 2] m, got {area!r}")
    if not (0.1 <= scale[0] <= scale[1] <= 10.0):
        raise ValueError(f"scale: expected 0.1 <= low <= high <= 10, got {scale!r}")
    rng = np.random.default_rng([int(seed), 29])
    picks = rng.choice(len(items), size=n, replace=False) if n <= len(items) else rng.integers(0, len(items), size=n)
    names, shapes, pieces, masses, radii, rotations, drops, colors = [], [], [], [], [], [], [], []
    dopts = DecompositionOptions()
    for i in picks:
        name, mesh = items[int(i)]
        v, f = _arrays(mesh)
        s = rng.uniform(*scale)
        c = 0.5 * (v.min(axis=0) + v.max(axis=0))
        v = v - c
        # Pieces of the unscaled mesh, scaled: a scaled convex piece is convex, and the cache hits.
        parts = [p * s for p in decompose(v, f, dopts).parts]
        v = v * s
        from .grasp import _mesh_volume

        vol = _mesh_volume(v, f, parts)
        names.append(name)
        shapes.append((v, f))
        pieces.append(parts)
        masses.append(max(density * vol, 0.005))
        radii.append(float(np.linalg.norm(v, axis=1).max()))
        rotations.append(_random_rotation(rng))
        drops.append([rng.uniform(-0.35, 0.35) * area[0], rng.uniform(-0.35, 0.35) * area[1]])
        colors.append(_hsv(rng.uniform(), rng.uniform(0.45, 0.9), rng.uniform(0.45, 0.95)))
    settled = _settle(
        pieces, masses, radii, rotations, np.asarray(drops), area if bin else None, bin_wall, friction, settle_seconds
    )
    objects, dropped, world = [], [], []
    from .. import io

    for k in range(n):
        v, f = shapes[k]
        T = settled[k]
        vw = v @ T[:3, :3].T + T[:3, 3]
        if vw[:, 2].max() < 0.0 or np.abs(vw[:, :2]).min(axis=0).max() > 1.0:
            dropped.append(names[k])
            continue
        objects.append(PileObject(names[k], io.Mesh(v, f), T, colors[k], len(objects) + 1))
        world.append((vw, f))
    if T_world_camera is None:
        T_world_camera = _look_at(
            np.array([-0.7 * np.sin(np.deg2rad(20.0)), 0.0, 0.7 * np.cos(np.deg2rad(20.0))]), np.zeros(3)
        )
    T_world_camera = np.asarray(T_world_camera, float)
    K = np.array([[focal, 0.0, 0.5 * width], [0.0, focal, 0.5 * height], [0.0, 0.0, 1.0]])
    T_cw = np.linalg.inv(T_world_camera)
    walls = []
    if bin:
        hx, hy = 0.5 * area[0], 0.5 * area[1]
        for sx, sy, ex in (
            (-1, 0, (0.01, 2 * hy + 0.02)),
            (1, 0, (0.01, 2 * hy + 0.02)),
            (0, -1, (2 * hx, 0.01)),
            (0, 1, (2 * hx, 0.01)),
        ):
            from .meshes import _box

            Tb = np.eye(4)
            Tb[:3, 3] = [sx * (hx + 0.005), sy * (hy + 0.005), 0.5 * bin_wall]
            b = _box([ex[0], ex[1], bin_wall], Tb)
            bv = np.asarray(b.vertices)
            walls.append((bv, np.asarray(b.faces)))
    zb, owner, normal = render_depth(world + walls, K, width, height, T_cw, planes=[(np.array([0.0, 0.0, 1.0]), 0.0)])
    labels = np.where((owner >= 0) & (owner < len(world)), owner + 1, 0).astype(np.int32)
    nrng = np.random.default_rng([int(seed), 31])
    depth = _sensor_depth(zb, normal, K, nrng, noise, grazing, edge_jump, edge_dropout)
    rgb = _colour_image(labels, np.asarray([np.zeros(3)] + [o.color for o in objects]), normal, T_world_camera, nrng)
    return PileScene(depth, rgb, labels, K, T_world_camera, objects, dropped)
