"""Scores graspxfer.perception.segment on the mOSD scenes (ground-truth label per point).

mOSD labels: 0 invalid, 1-9 table, 20-29 the (parts of the) first object, 30-39 the second, ...;
an object whose visible surface is split by an occluder has one label per disjoint part. An object
(label // 10) counts as found when one cluster covers it with IoU >= 0.5, computed over scene
pixels; part recall is the same per label. A cluster is correct when it matches an object or one of
its parts with IoU >= 0.5; precision is the fraction of correct clusters. Prints per-scene and
overall numbers with the settings used.

Scenes are grouped by mOSD's subsets (learn 0-16 boxes, 17-24 stacked, 25-32 occluded, 33-44
cylindrical; test scenes also mixed and complex), with totals per subset.

    PYTHONPATH=python python benchmarks/segment_mosd.py [--data DIR] [--method lccp|dbscan] [--no-color] ...
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

import numpy as np

from graspxfer import io, perception

DEFAULT = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real" / "scenes" / "mosd"


def iou_matrix(clusters: list[np.ndarray], labels: np.ndarray, targets: list[int], key) -> np.ndarray:
    """IoU over pixels of every cluster (rows) with every ground-truth target (columns)."""
    keyed = key(labels)
    sizes = np.array([int((keyed == t).sum()) for t in targets])
    iou = np.zeros((len(clusters), len(targets)))
    for i, c in enumerate(clusters):
        lab = keyed[c]
        for j, t in enumerate(targets):
            inter = int((lab == t).sum())
            iou[i, j] = inter / (len(c) + sizes[j] - inter)
    return iou


# mOSD's subsets (its README): learn and test scenes by number.
SUBSETS = {
    "learn": [(0, 16, "boxes"), (17, 24, "stacked"), (25, 32, "occluded"), (33, 44, "cylindrical")],
    "test": [
        (0, 15, "boxes"),
        (16, 23, "stacked"),
        (24, 30, "occluded"),
        (31, 42, "cylindrical"),
        (43, 54, "mixed"),
        (55, 65, "complex"),
    ],
}


def subset_of(stem: str) -> str:
    """The mOSD subset of a scene named learnN or testN ("other" for any other name)."""
    m = re.fullmatch(r"(learn|test)(\d+)", stem)
    if m:
        k = int(m.group(2))
        for lo, hi, name in SUBSETS[m.group(1)]:
            if lo <= k <= hi:
                return name
    return "other"


def scene_order(path: Path):
    m = re.fullmatch(r"([a-z]+)(\d+)", path.stem)
    return (m.group(1), int(m.group(2))) if m else (path.stem, -1)


def main(argv: list[str] | None = None) -> int:
    defaults = perception.SegmentationConfig()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=DEFAULT)
    ap.add_argument("--method", choices=["lccp", "dbscan"], default=defaults.method.name.lower())
    ap.add_argument("--no-color", action="store_true", help="segment geometry only (ignore the scenes' RGB)")
    for name in (
        "voxel_size",
        "plane_distance",
        "plane_noise_sigmas",
        "cluster_eps",
        "crease_angle",
        "crease_fraction",
        "outlier_std_ratio",
        "normal_radius",
        "supervoxel_seed",
        "color_importance",
        "concavity_tolerance",
        "container_score",
        "container_distance",
        "seam_color_distance",
        "occluded_gap",
        "occluded_color_distance",
    ):
        ap.add_argument("--" + name.replace("_", "-"), type=float, default=getattr(defaults, name))
    for name in (
        "max_planes",
        "cluster_min_points",
        "min_cluster_points",
        "max_cluster_points",
        "outlier_neighbours",
        "min_segment_supervoxels",
    ):
        ap.add_argument("--" + name.replace("_", "-"), type=int, default=getattr(defaults, name))
    args = ap.parse_args(argv)
    files = sorted(args.data.glob("*.pcd"), key=scene_order)
    if not files:
        print(f"no mOSD scenes under {args.data}; nothing to score")
        return 0
    fields = {k: v for k, v in vars(args).items() if k not in ("data", "method", "no_color")}
    config = perception.SegmentationConfig(**fields)
    config.method = perception.ClusterMethod.Lccp if args.method == "lccp" else perception.ClusterMethod.Dbscan
    print("settings:", config, "colour:", "off" if args.no_color else "on")
    part = lambda lab: lab  # noqa: E731
    whole = lambda lab: lab // 10  # noqa: E731
    header = (
        f"{'scene':8s} {'subset':11s} {'objects':>7s} {'found':>5s} {'recall':>6s}   {'parts':>5s} {'found':>5s} "
        f"{'recall':>6s}   {'clusters':>8s} {'correct':>7s} {'precision':>9s} {'ms':>6s}"
    )
    print(header)
    totals: dict[str, np.ndarray] = {}
    times = []
    for f in files:
        scene = io.read_cloud_data(f, keep_invalid=True)
        labels = scene.labels.astype(np.int64)
        colors = None if args.no_color or scene.colors.shape[0] == 0 else scene.colors
        t0 = time.perf_counter()
        result = perception.segment(scene.points, config, colors=colors)
        times.append(time.perf_counter() - t0)
        clusters = [o.indices for o in result.objects]
        parts = sorted(int(v) for v in np.unique(labels[labels >= 20]))
        objects = sorted({p // 10 for p in parts})
        iou_obj = iou_matrix(clusters, labels, objects, whole)
        iou_part = iou_matrix(clusters, labels, parts, part)
        found_obj = int((iou_obj.max(axis=0, initial=0) >= 0.5).sum())
        found_part = int((iou_part.max(axis=0, initial=0) >= 0.5).sum())
        # A cluster is correct when it is an object or one of its labelled (occlusion-separated) parts.
        best = np.maximum(iou_obj.max(axis=1, initial=0), iou_part.max(axis=1, initial=0))
        correct = int((best >= 0.5).sum())
        row = np.array([len(objects), found_obj, len(parts), found_part, len(clusters), correct])
        sub = subset_of(f.stem)
        totals[sub] = totals.get(sub, np.zeros(6, dtype=int)) + row
        print(
            f"{f.stem:8s} {sub:11s} {len(objects):7d} {found_obj:5d} {found_obj / max(len(objects), 1):6.0%}   "
            f"{len(parts):5d} {found_part:5d} {found_part / max(len(parts), 1):6.0%}   {len(clusters):8d} {correct:7d} "
            f"{correct / max(len(clusters), 1):9.0%} {1e3 * times[-1]:6.0f}"
        )
    print()
    print(
        f"{'subset':11s} {'scenes':>6s} {'objects':>7s} {'recall':>7s} {'clusters':>8s} {'precision':>9s} {'part recall':>11s}"
    )
    counts = {}
    for f in files:
        counts[subset_of(f.stem)] = counts.get(subset_of(f.stem), 0) + 1
    for sub, t in list(totals.items()) + [("overall", sum(totals.values()))]:
        n_obj, f_obj, n_part, f_part, n_cl, n_ok = t
        scenes = len(files) if sub == "overall" else counts[sub]
        print(
            f"{sub:11s} {scenes:6d} {n_obj:7d} {f_obj / max(n_obj, 1):7.1%} {n_cl:8d} {n_ok / max(n_cl, 1):9.1%} "
            f"{f_part / max(n_part, 1):11.1%}"
        )
    n_obj, f_obj, n_part, f_part, n_cl, n_ok = sum(totals.values())
    print(
        f"object recall {f_obj / max(n_obj, 1):.1%} ({f_obj}/{n_obj}), precision {n_ok / max(n_cl, 1):.1%} "
        f"({n_ok}/{n_cl}); part recall {f_part / max(n_part, 1):.1%} ({f_part}/{n_part}); "
        f"{1e3 * np.median(times):.0f} ms median per scene"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
