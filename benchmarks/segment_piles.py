"""perception.segment on piles made by physics (graspxfer.sim.pile_scene), scored against their
per-pixel ground truth as segment_mosd.py scores mOSD.

Each seed drops 10-15 meshes (10 + seed % 6) over a 24 cm square of the table: the demo's
objects (two of each category) and, when ../shared/data/real is there, its real category meshes
and untaught YCB objects. The camera is 0.7 m away, tilted 20 degrees, 640 x 480, with the
sensor model of pile_scene (range noise, no return at grazing angles, lost pixels behind depth
edges). An object counts when at least --min-pixels of it are seen (returned pixels); it is
found when one cluster covers it with IoU >= 0.5 over the returned pixels; a cluster is correct
when it matches an object with IoU >= 0.5. Seeds 0-9 are the tuning part, 10-19 the evaluation
part (written before anything was tuned); both are printed.

    python benchmarks/segment_piles.py [--seeds 0-19] [--no-color] [--method lccp|dbscan] [--bin]
        [--seam-color-distance 0.08] [--no-join-occluded] [--split-colours]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np

from graspxfer import perception, sim
from graspxfer.sim import pile

sys.path.insert(0, str(Path(__file__).resolve().parent))
from segment_mosd import iou_matrix  # noqa: E402

REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real"


def seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def score(scene: pile.PileScene, clusters: list[np.ndarray], min_pixels: int) -> tuple[int, int, int, int]:
    """(objects seen, found, clusters, correct) of one pile."""
    labels = scene.label_array()
    valid = np.isfinite(scene.points()[:, 2])
    lab = np.where(valid, labels, -1)
    targets = [int(t) for t in np.unique(lab[lab > 0]) if (lab == t).sum() >= min_pixels]
    iou = iou_matrix(clusters, lab, targets, lambda x: x)
    found = int((iou.max(axis=0, initial=0) >= 0.5).sum())
    correct = int((iou.max(axis=1, initial=0) >= 0.5).sum())
    return len(targets), found, len(clusters), correct


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument("--no-color", action="store_true")
    ap.add_argument("--method", choices=["lccp", "dbscan"], default=None)
    ap.add_argument("--bin", action="store_true", help="drop into a bin (walls 8 cm high) instead of onto the table")
    ap.add_argument("--min-pixels", type=int, default=150, help="pixels seen for an object to count")
    ap.add_argument(
        "--seam-color-distance",
        type=float,
        default=None,
        help="segmentation.seam_color_distance (0: colour ignored in the joins after LCCP)",
    )
    ap.add_argument("--no-join-occluded", action="store_true", help="segmentation.join_occluded off")
    ap.add_argument("--split-colours", action="store_true", help="segmentation.split_colours on (off by default)")
    args = ap.parse_args(argv)
    if not sim.available():
        print("skipped: MuJoCo is not installed (pip install 'graspxfer[sim]')")
        return 0
    meshes = pile.pile_meshes(str(REAL) if REAL.is_dir() else None)
    config = perception.SegmentationConfig()
    if args.seam_color_distance is not None:
        config.seam_color_distance = args.seam_color_distance
    config.join_occluded = not args.no_join_occluded
    config.split_colours = args.split_colours
    if args.method:
        config.method = perception.ClusterMethod.Lccp if args.method == "lccp" else perception.ClusterMethod.Dbscan
    totals = {"tune": np.zeros(4, int), "eval": np.zeros(4, int)}
    times = []
    print(f"{len(meshes)} meshes; settings: {config}; colour: {'off' if args.no_color else 'on'}")
    print(f"{'seed':>4s} {'part':4s} {'objects':>7s} {'found':>5s} {'clusters':>8s} {'correct':>7s}  {'ms':>5s}")
    for s in seeds(args.seeds):
        scene = pile.pile_scene(meshes, n=10 + s % 6, seed=s, bin=args.bin)
        t0 = time.perf_counter()
        res = perception.segment(scene.points(), config, colors=None if args.no_color else scene.colors())
        times.append(time.perf_counter() - t0)
        row = np.array(score(scene, [o.indices for o in res.objects], args.min_pixels))
        part = "tune" if s < 10 else "eval"
        totals[part] += row
        print(f"{s:4d} {part:4s} {row[0]:7d} {row[1]:5d} {row[2]:8d} {row[3]:7d}  {1e3 * times[-1]:5.0f}", flush=True)
    for part, t in totals.items():
        if t[0]:
            print(
                f"{part}: object recall {t[1] / t[0]:.1%} ({t[1]}/{t[0]}), precision {t[3] / max(t[2], 1):.1%} "
                f"({t[3]}/{t[2]})"
            )
    print(f"segmentation: {1e3 * np.median(times):.0f} ms median per scene")
    return 0


if __name__ == "__main__":
    sys.exit(main())
