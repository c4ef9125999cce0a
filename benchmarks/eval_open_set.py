"""Open set: are objects of no taught category called unknown, and are the category meshes still
recognised? The ROC of the unknown decision and its operating point.

The database is eval_one_view.py's (one template per category: cups, wrenches, pliers, clamps,
each the full-view scan of a real mesh of ../shared/data/real/objects). The objects are every real
category mesh (positives: their category must be recognised) and every mesh of
../shared/data/real/untaught (negatives: no taught category; must be called unknown), each resting
in a stable pose at a random yaw and seen by the demo's sensor model from one camera (straight
above or at 45 degrees, alternating; --poses per object) and once from all round (full view).

The meshes are split into a tuning part and an evaluation part by file name before anything is
tuned (split(): every other file in sorted order within the category meshes and within the
untaught meshes); the default decision rule was chosen on the tuning part alone, and both parts
are reported.

    PYTHONPATH=python python benchmarks/eval_open_set.py [--poses 4] [--seed 0] [--json out.json]
        [--part tune|eval|all]

Printed: per object, how many views were called unknown and what was recognised; the ROC of
the decision score (RecognitionResult.known_score: unknown when it exceeds
recognition.unknown_threshold) over the positives' and negatives' views, its AUC, and the
recall of the known objects and the rejection rate of the untaught ones at the default threshold;
then the same for the rigid-coverage floor (recognition.min_rigid_coverage) swept.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import zlib
from pathlib import Path
from typing import Optional

import numpy as np

import graspxfer as gx
from graspxfer import sim
from graspxfer.demo import demo_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from eval_one_view import build_database, camera, read_mesh, rot_z, stable_pose  # noqa: E402
from eval_real_objects import REAL  # noqa: E402

UNTAUGHT = REAL.parent / "untaught"
#: category folder -> the template category of build_database()
CATEGORY = {"cups": "cups", "wrenches": "wrenches", "pliers": "pliers", "clamps": "clamps"}


def object_files() -> tuple[list[Path], list[Path]]:
    known = sorted(p for p in REAL.glob("*/*") if p.suffix in (".obj", ".ply") and not p.name.endswith("_points_m.ply"))
    untaught = sorted(UNTAUGHT.glob("*.obj")) if UNTAUGHT.is_dir() else []
    return known, untaught


def split(files: list[Path]) -> dict[str, list[Path]]:
    """The tuning part (even positions in sorted order) and the evaluation part (odd)."""
    return {"tune": files[0::2], "eval": files[1::2]}


def views(mesh: gx.io.Mesh, poses: int, rng: np.random.Generator):
    """(name, cloud, normals, T_camera_table) for `poses` one-camera views and one full view."""
    T_rest = stable_pose(mesh)
    for k in range(poses):
        elevation = 90.0 if k % 2 == 0 else 45.0
        T_table_mesh = rot_z(rng.uniform(0, 2 * np.pi)) @ T_rest
        T_ct = camera(elevation, rng.uniform(0, 2 * np.pi), np.array([0, 0, 0.02]))
        c, n = sim.sense_mesh(mesh, T_table_mesh, view="partial", T_camera_table=T_ct, seed=int(rng.integers(1 << 31)))
        yield f"view{k}", c, n, T_ct
    T_table_mesh = rot_z(rng.uniform(0, 2 * np.pi)) @ T_rest
    T_ct = sim.default_T_camera_table()
    c, n = sim.sense_mesh(mesh, T_table_mesh, view="full", T_camera_table=T_ct, seed=int(rng.integers(1 << 31)))
    yield "full", c, n, T_ct


def features(res) -> dict:
    """What the unknown decision can use, of the recognised (best-ranked) template."""
    b = res.scores[res.template_index]
    return {
        "known": bool(res.known),
        "category": res.category,
        "nearest": res.nearest_category,
        "known_score": float(res.normalized_score),
        "normalized": float(b.normalized_score),
        "intrinsic": float(b.intrinsic_score),
        "strain": float(b.strain),
        "object_coverage": float(b.object_coverage),
        "template_coverage": float(b.template_coverage),
        "rigid_object_coverage": float(b.rigid_object_coverage),
        "min_rigid_coverage": float(b.min_rigid_coverage),
        "rigid_template_coverage": float(b.rigid_template_coverage),
        "intrinsic_object_coverage": float(b.intrinsic_object_coverage),
        "intrinsic_template_coverage": float(b.intrinsic_template_coverage),
        "unexplained": float(b.unexplained),
        "rigid_normalized": float(max(0.0, b.rigid_dissimilarity - b.sampling_dissimilarity) / res.object_rms_radius),
        "single_view": bool(res.single_view),
        "reason": res.reason,
    }


def roc(pos, neg) -> tuple[float, list[tuple[float, float, float]]]:
    """AUC of "score above threshold = unknown" (neg should score high) and the (threshold, TPR of
    rejection, FPR = known objects rejected) curve."""
    pos, neg = np.asarray(pos, float), np.asarray(neg, float)
    thresholds = np.unique(np.concatenate([pos, neg, [np.inf]]))
    curve = [(float(t), float(np.mean(neg >= t)), float(np.mean(pos >= t))) for t in thresholds]
    # AUC = P(neg > pos) + 0.5 P(equal)
    auc = (
        float(np.mean((neg[:, None] > pos[None, :]) + 0.5 * (neg[:, None] == pos[None, :])))
        if len(pos) and len(neg)
        else float("nan")
    )
    return auc, curve


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--poses", type=int, default=4, help="one-camera views per object (alternating above / 45 degrees)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--part", choices=("tune", "eval", "all"), default="all")
    ap.add_argument("--json", help="write every view's features here")
    ap.add_argument(
        "--demo",
        type=int,
        default=0,
        metavar="N",
        help="also the built-in demo data (N objects per category, partial and full view, seed "
        "--seed; tune part) against its own templates: none may be called unknown",
    )
    args = ap.parse_args(argv)
    if not REAL.is_dir() or not UNTAUGHT.is_dir():
        print(f"skipped: {REAL} or {UNTAUGHT} is absent")
        return 0
    rng = np.random.default_rng(args.seed)
    db, _ = build_database(rng)
    known, untaught = object_files()
    parts = {"known": split(known), "untaught": split(untaught)}
    rows = []
    for group, files in (("known", known), ("untaught", untaught)):
        for path in files:
            part = "tune" if path in parts[group]["tune"] else "eval"
            if args.part != "all" and part != args.part:
                continue
            mesh = read_mesh(path)
            orng = np.random.default_rng([args.seed, zlib.crc32(path.name.encode())])
            t0 = time.perf_counter()
            out = []
            for name, cloud, _normals, T_ct in views(mesh, args.poses, orng):
                config = demo_config(T_ct)
                recognizer = gx.recognition.Recognizer(db, config.recognition)
                res = recognizer.recognize(np.ascontiguousarray(cloud))
                f = features(res)
                f.update(
                    {
                        "object": path.name,
                        "group": group,
                        "part": part,
                        "view": name,
                        "truth": CATEGORY.get(path.parent.name, "unknown") if group == "known" else "unknown",
                    }
                )
                out.append(f)
            rows += out
            calls = ", ".join(f"{f['view']}:{f['category']}" for f in out)
            print(f"{group:8s} {part:4s} {path.name:42s} {calls}  ({time.perf_counter() - t0:.1f} s)", flush=True)
    if args.demo:
        from graspxfer.demo import demo_database

        for view in ("partial", "full"):
            d = sim.make_demo(seed=args.seed, n_per_category=args.demo, view=view)
            recognizer = gx.recognition.Recognizer(
                demo_database(d.templates), demo_config(d.T_camera_table).recognition
            )
            out = []
            for i, obj in enumerate(d.test_objects):
                f = features(recognizer.recognize(np.ascontiguousarray(obj.cloud)))
                f.update(
                    {
                        "object": f"demo_{obj.category}_{i}",
                        "group": "demo",
                        "part": "tune",
                        "view": "full" if view == "full" else f"view{i % 2}",
                        "truth": obj.category,
                    }
                )
                out.append(f)
            rows += out
            right = sum(f["category"] == f["truth"] for f in out)
            print(
                f"demo     {view:7s}: {right}/{len(out)} recognised, "
                f"{sum(f['category'] == 'unknown' for f in out)} called unknown",
                flush=True,
            )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    report(rows, demo_config(np.eye(4)).recognition.unknown_threshold)
    return 0


def floor_sweep(rows: list[dict], threshold: float) -> None:
    """Recognition.min_rigid_coverage swept on the one-view views of both real parts: unknown when
    the score exceeds the threshold or the recognised template's rigid fit covers less than the
    floor (the best-ranked template only, so approximate where a runner-up would have decided)."""
    one = [r for r in rows if r["group"] != "demo" and r["view"] != "full"]
    pos = [r for r in one if r["group"] == "known" and r["nearest"] == r["truth"]]
    neg = [r for r in one if r["group"] == "untaught"]
    if not pos or not neg:
        return
    default = demo_config(np.eye(4)).recognition.min_rigid_coverage
    print(f"\nmin_rigid_coverage, one view, both parts (unknown_threshold {threshold:g}; operating point {default:g}):")
    print("      floor   untaught called unknown   known objects called unknown")
    for f in sorted({0.0, 0.5, 0.6, default, 0.8, 0.9}):

        def unknown(r, f=f):
            return r["known_score"] > threshold or r["rigid_object_coverage"] < f

        mark = "  <- default" if f == default else ""
        print(
            f"  {f:9.2f}   {100.0 * np.mean([unknown(r) for r in neg]):22.1f} %   "
            f"{100.0 * np.mean([unknown(r) for r in pos]):27.1f} %{mark}"
        )


def report(rows: list[dict], threshold: float) -> None:
    """Recognition and rejection per part and view kind; the ROC of the decision score over the
    one-view views of both real parts (a known object's view counts when its category is the
    nearest: rejecting a view that was recognised wrongly costs nothing)."""
    real = [r for r in rows if r["group"] != "demo"]
    for part in ("tune", "eval", "all"):
        sel = [r for r in real if part == "all" or r["part"] == part]
        for view in ("one view", "full view"):
            v = [r for r in sel if (r["view"] == "full") == (view == "full view")]
            pos = [r for r in v if r["group"] == "known"]
            neg = [r for r in v if r["group"] == "untaught"]
            if not pos or not neg:
                continue
            auc, _ = roc([r["known_score"] for r in pos if r["nearest"] == r["truth"]], [r["known_score"] for r in neg])
            right = sum(r["category"] == r["truth"] for r in pos)
            rejected = sum(r["category"] == "unknown" for r in neg)
            print(
                f"{part:4s} {view:9s}: known objects recognised {right}/{len(pos)} = {100.0 * right / len(pos):5.1f} %, "
                f"untaught called unknown {rejected}/{len(neg)} = {100.0 * rejected / len(neg):5.1f} %, "
                f"ROC AUC {auc:.3f}"
            )
    demo = [r for r in rows if r["group"] == "demo"]
    if demo:
        right = sum(r["category"] == r["truth"] for r in demo)
        print(
            f"demo          : recognised {right}/{len(demo)}, called unknown {sum(r['category'] == 'unknown' for r in demo)}"
        )
    one = [r for r in real if r["view"] != "full"]
    pos = np.array([r["known_score"] for r in one if r["group"] == "known" and r["nearest"] == r["truth"]])
    neg = np.array([r["known_score"] for r in one if r["group"] == "untaught"])
    if len(pos) and len(neg):
        print(
            f"\nROC, one view, both parts (known_score above the threshold = unknown; operating point {threshold:g}):"
        )
        print("  threshold   untaught called unknown   known objects called unknown")
        for t in sorted({0.05, 0.1, 0.15, threshold, 0.25, 0.3, 0.4, 0.6}):
            mark = "  <- default" if t == threshold else ""
            print(f"  {t:9.3f}   {100.0 * np.mean(neg > t):22.1f} %   {100.0 * np.mean(pos > t):27.1f} %{mark}")
    floor_sweep(rows, threshold)


if __name__ == "__main__":
    sys.exit(main())
