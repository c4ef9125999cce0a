"""Synthetic object categories (~10 cm, metres) for the recognition tests and benchmarks.

Each shape is a union of simple surface patches sampled uniformly by area, so two calls with
different seeds give two independent scans of the same surface. `mug`, `bracket` and `hammer`
have no rotational symmetry (their pose is unique); `bottle`, `box` and `bowl` do.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

Patch = tuple[float, Callable[[np.random.Generator, int], np.ndarray]]


def _cylinder(r: float, z0: float, z1: float, centre=(0.0, 0.0)) -> Patch:
    def f(rng, n):
        a = rng.uniform(0, 2 * np.pi, n)
        return np.c_[centre[0] + r * np.cos(a), centre[1] + r * np.sin(a), rng.uniform(z0, z1, n)]

    return 2 * np.pi * r * (z1 - z0), f


def _disc(r: float, z: float, r0: float = 0.0) -> Patch:
    def f(rng, n):
        a = rng.uniform(0, 2 * np.pi, n)
        rr = np.sqrt(rng.uniform(r0**2, r**2, n))
        return np.c_[rr * np.cos(a), rr * np.sin(a), np.full(n, z)]

    return np.pi * (r**2 - r0**2), f


def _box(lo, hi) -> list[Patch]:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    out: list[Patch] = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        area = (hi[u] - lo[u]) * (hi[v] - lo[v])
        for side in (lo[axis], hi[axis]):

            def f(rng, n, axis=axis, u=u, v=v, side=side):
                p = np.empty((n, 3))
                p[:, axis] = side
                p[:, u] = rng.uniform(lo[u], hi[u], n)
                p[:, v] = rng.uniform(lo[v], hi[v], n)
                return p

            out.append((area, f))
    return out


def _torus_arc(R: float, r: float, b0: float, b1: float, offset) -> Patch:
    def f(rng, n):
        b = rng.uniform(b0, b1, n)
        a = rng.uniform(0, 2 * np.pi, n)
        return np.c_[
            offset[0] + (R + r * np.cos(a)) * np.cos(b),
            offset[1] + r * np.sin(a),
            offset[2] + (R + r * np.cos(a)) * np.sin(b),
        ]

    return (b1 - b0) * R * 2 * np.pi * r, f


def _sample(patches: list[Patch], n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    areas = np.array([a for a, _ in patches])
    counts = rng.multinomial(n, areas / areas.sum())
    pts = np.concatenate([f(rng, int(c)) for (_, f), c in zip(patches, counts) if c > 0])
    return pts[rng.permutation(len(pts))]


def mug(n: int = 1000, seed: int = 0, radius: float = 0.04, height: float = 0.1) -> np.ndarray:
    """Open cylinder with a bottom and a handle on +x."""
    return _sample(
        [
            _cylinder(radius, 0, height),
            _disc(radius, 0.0),
            _torus_arc(0.025, 0.006, -np.pi / 2, np.pi / 2, (radius, 0.0, height / 2)),
        ],
        n,
        seed,
    )


def bottle(n: int = 1000, seed: int = 0) -> np.ndarray:
    """Body, shoulder ring, neck and cap (rotationally symmetric)."""
    return _sample(
        [
            _cylinder(0.03, 0, 0.09),
            _disc(0.03, 0.0),
            _disc(0.03, 0.09, 0.012),
            _cylinder(0.012, 0.09, 0.13),
            _disc(0.012, 0.13),
        ],
        n,
        seed,
    )


def box(n: int = 1000, seed: int = 0) -> np.ndarray:
    """A 10 x 6 x 4 cm cuboid."""
    return _sample(_box((-0.05, -0.03, 0.0), (0.05, 0.03, 0.04)), n, seed)


def bracket(n: int = 1000, seed: int = 0) -> np.ndarray:
    """An L-bracket with unequal arms (10 cm and 6 cm, 4 cm wide, 1 cm thick)."""
    return _sample(_box((0.0, 0.0, 0.0), (0.1, 0.04, 0.01)) + _box((0.0, 0.0, 0.01), (0.01, 0.04, 0.06)), n, seed)


def hammer(n: int = 1000, seed: int = 0) -> np.ndarray:
    """A handle with a head that sticks out further on one side."""
    return _sample(
        _box((-0.01, -0.006, 0.0), (0.01, 0.006, 0.09)) + _box((-0.015, -0.045, 0.09), (0.015, 0.02, 0.11)), n, seed
    )


def bowl(n: int = 1000, seed: int = 0) -> np.ndarray:
    """A hemispherical shell of radius 5 cm with a flat foot."""

    def cap(rng, k):
        v = rng.normal(size=(k, 3))
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        v[:, 2] = -np.abs(v[:, 2])
        return 0.05 * v + np.array([0, 0, 0.05])

    return _sample([(2 * np.pi * 0.05**2, cap), _disc(0.02, 0.0)], n, seed)


SHAPES: dict[str, Callable[..., np.ndarray]] = {
    "mug": mug,
    "bottle": bottle,
    "box": box,
    "bracket": bracket,
    "hammer": hammer,
    "bowl": bowl,
}
ASYMMETRIC = ("mug", "bracket", "hammer")


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def pose(R: np.ndarray, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def surface_grasps(cloud: np.ndarray, k: int = 3, seed: int = 0) -> list[np.ndarray]:
    """k poses centred on the cloud's points, closing axis towards the centroid."""
    rng = np.random.default_rng(seed)
    c = cloud.mean(axis=0)
    out = []
    for i in rng.choice(len(cloud), k, replace=False):
        y = c - cloud[i]
        y /= np.linalg.norm(y)
        z = np.cross(y, [0.0, 0.0, 1.0]) if abs(y[2]) < 0.9 else np.cross(y, [1.0, 0.0, 0.0])
        z /= np.linalg.norm(z)
        out.append(pose(np.c_[np.cross(y, z), y, z], cloud[i] + 0.3 * (c - cloud[i])))
    return out
