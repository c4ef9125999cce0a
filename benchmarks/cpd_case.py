"""The warped-mug registration case shared by the CPD benchmarks (units: metres).

Source: a clean, area-uniform sample of a mug-like surface (wall, bottom, half-torus handle).
Target: an independent sample of the same surface after a known smooth warp (a bulge of the wall,
a bend of the axis, a scale and a small rotation), with Gaussian noise and a fraction of outliers
drawn uniformly from the bounding box. `truth` is the warp applied to the source points, so a
registration's error is the mean distance between its warped source points and `truth`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synthetic import rot_x, rot_y, rot_z

BETA, LAMBDA, W = 2.0, 50.0, 0.1
SEED = 20240611

# ---------------------------------------------------------------------------------------------
# The warped-mug case (metres)
# ---------------------------------------------------------------------------------------------
MUG_RADIUS, MUG_HEIGHT = 0.040, 0.100
HANDLE_MAJOR, HANDLE_TUBE = 0.030, 0.006  # half torus on the wall, centred at half height


def mug_surface(n: int, rng: np.random.Generator) -> np.ndarray:
    """n points uniformly distributed (by area) on the wall, the bottom and the handle."""
    R, H, a, r = MUG_RADIUS, MUG_HEIGHT, HANDLE_MAJOR, HANDLE_TUBE
    areas = np.array([2 * np.pi * R * H, np.pi * R**2, (2 * np.pi * r) * (np.pi * a)])
    part = rng.choice(3, size=n, p=areas / areas.sum())
    out = np.empty((n, 3))
    k = part == 0  # wall
    phi = rng.uniform(0, 2 * np.pi, k.sum())
    out[k] = np.c_[R * np.cos(phi), R * np.sin(phi), rng.uniform(0, H, k.sum())]
    k = part == 1  # bottom disc
    phi, rho = rng.uniform(0, 2 * np.pi, k.sum()), R * np.sqrt(rng.uniform(size=k.sum()))
    out[k] = np.c_[rho * np.cos(phi), rho * np.sin(phi), np.zeros(k.sum())]
    k = part == 2  # handle: half torus in the xz plane, area element (a + r cos alpha)
    m = int(k.sum())
    b, al = np.empty(0), np.empty(0)
    while b.size < m:
        bb = rng.uniform(-np.pi / 2, np.pi / 2, 2 * m + 16)
        aa = rng.uniform(0, 2 * np.pi, 2 * m + 16)
        keep = rng.uniform(size=aa.size) * (a + r) < a + r * np.cos(aa)
        b, al = np.r_[b, bb[keep]], np.r_[al, aa[keep]]
    b, al = b[:m], al[:m]
    radial = np.c_[np.cos(b), np.zeros(m), np.sin(b)]  # outward from the centre line, in xz
    centre = np.c_[R + a * np.cos(b), np.zeros(m), H / 2 + a * np.sin(b)]
    out[k] = centre + r * (np.cos(al)[:, None] * radial + np.sin(al)[:, None] * np.array([0.0, 1.0, 0.0]))
    return out


WARP_ROTATION = rot_z(np.radians(8.0)) @ rot_y(np.radians(-6.0)) @ rot_x(np.radians(4.0))  # about 10.7 degrees
WARP_SCALE = 1.15
WARP_TRANSLATION = np.array([0.030, -0.020, 0.010])
BULGE, BULGE_WIDTH = 0.15, 0.35  # +15% radius at half height, Gaussian profile in z / H
BEND_ANGLE = np.radians(25.0)  # the axis bends by this much from bottom to top


def true_warp(p: np.ndarray) -> np.ndarray:
    """The ground-truth deformation: bulge, bend, then a similarity."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    f = 1.0 + BULGE * np.exp(-(((z - 0.5 * MUG_HEIGHT) / (BULGE_WIDTH * MUG_HEIGHT)) ** 2))
    x, y = f * x, f * y
    rho = MUG_HEIGHT / BEND_ANGLE  # bend about the line x = rho, parallel to y
    theta = z / rho
    q = np.c_[rho - (rho - x) * np.cos(theta), y, (rho - x) * np.sin(theta)]
    return WARP_SCALE * q @ WARP_ROTATION.T + WARP_TRANSLATION


@dataclass
class Case:
    size: int
    source: np.ndarray  # (M, 3) clean mug sample, metres
    target: np.ndarray  # (N, 3) warped, noisy, with outliers, metres
    truth: np.ndarray  # (M, 3) true_warp(source)


def make_case(size: int, seed: int = SEED, noise: float = 0.001, outliers: float = 0.05) -> Case:
    rng_s = np.random.default_rng([seed, size, 0])
    rng_t = np.random.default_rng([seed, size, 1])
    source = mug_surface(size, rng_s)
    n_out = int(round(outliers * size))
    surf = true_warp(mug_surface(size - n_out, rng_t))
    surf += rng_t.normal(scale=noise, size=surf.shape)
    lo, hi = surf.min(axis=0), surf.max(axis=0)
    target = np.r_[surf, rng_t.uniform(lo, hi, size=(n_out, 3))]
    target = target[rng_t.permutation(size)]
    return Case(size, source, target, true_warp(source))


def normalisation(p: np.ndarray) -> tuple[np.ndarray, float]:
    mu = p.mean(axis=0)
    return mu, float(np.sqrt(((p - mu) ** 2).sum(axis=1).mean()))


def gt_error_mm(case: Case, warped_n: np.ndarray, mu_t: np.ndarray, s_t: float) -> float:
    """Mean distance (mm) between warped source points, given in the target's normalised units, and the truth."""
    warped = warped_n * s_t + mu_t
    return float(np.linalg.norm(warped - case.truth, axis=1).mean() * 1000.0)
