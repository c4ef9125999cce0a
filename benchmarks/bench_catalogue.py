"""A catalogue of many templates: exhaustive recognition against the shortlist, side by side in one
process, and batch evaluation of the demo on Ray against one serial worker.

The catalogue: the 6 demo templates, then generated instances of the 6 categories in turn
(sim.make_test_set, seed 100, full views, moved into their object frames), and, when
../shared/data/real is there, its 12 real objects (categories "real_cups", ... : distractors no
demo object belongs to) spread evenly through the instances; the first N form the catalogue of N.

1. Time per object (demo objects of seed 0, --curve-per-category of each, full view) for N = 6, 12, 24, 48,
   100 templates, exhaustive (shortlist off) and with the default shortlist, and each time over
   the time of the 6-template catalogue (target at 100: shortlist <= 2x).
2. Classification at 100 templates, exhaustive and shortlist, on demo seeds 0-3, full and
   one-view (partial) clouds, --per-category objects of each category per seed and view: how many
   agree (target: all) and how many are right.
3. Ray: the demo (seed 0, 20 per category, 120 objects) on 2 local Ray workers with one thread
   each against one serial single-thread worker: throughput ratio (target >= 1.7) and whether
   the results are identical (they must be). Skipped without Ray.

    PYTHONPATH=python python benchmarks/bench_catalogue.py [--per-category 2] [--skip-ray]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

import graspxfer
from graspxfer import batch, demo, sim

REAL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "real" / "objects"
SIZES = (6, 12, 24, 48, 100)


def real_templates(points: int = 1000) -> list:
    """The real objects as templates (no grasps), or [] when the folder is absent."""
    if not REAL.is_dir():
        return []
    out = []
    files = sorted(p for p in REAL.rglob("*") if p.suffix == ".obj" or p.name.endswith("_points_m.ply"))
    for k, f in enumerate(files):
        if f.suffix == ".obj":
            X = graspxfer.io.sample_surface(graspxfer.io.read_mesh(str(f), 1.0), points, 1000 + k)
        else:
            X = graspxfer.io.read_cloud(str(f))
        X = np.ascontiguousarray(X - X.mean(axis=0))
        out.append(graspxfer.Template(f"real_{f.parent.name}", f"real_{f.stem}", X))
    return out


def object_frame_template(o: sim.TestObject) -> graspxfer.Template:
    """A generated test object as a template: its cloud and normals moved into its object frame."""
    T = np.linalg.inv(o.T_camera_object)
    R, t = T[:3, :3], T[:3, 3]
    return graspxfer.Template(
        o.category, o.name, np.ascontiguousarray(o.cloud @ R.T + t), np.ascontiguousarray(o.normals @ R.T)
    )


def catalogue(n: int = 100) -> list:
    templates = [t for t in demo.demo_database(sim.make_demo(seed=0, n_per_category=1).templates).templates]
    real = real_templates()
    per_cat = -(-(n - len(templates) - len(real)) // len(sim.CATEGORIES))
    sets = {c: sim.make_test_set(c, per_cat, seed=100) for c in sim.CATEGORIES}
    instances = []
    for i in range(per_cat):
        for c in sim.CATEGORIES:
            instances.append(object_frame_template(sets[c][i]))
    rest = n - len(templates)
    instances = instances[: rest - len(real)]
    # The real objects spread evenly through the instances (so the larger catalogues hold some).
    merged = list(instances)
    for j, t in enumerate(real):
        merged.insert(min(len(merged), round((j + 1) * len(merged) / (len(real) + 1)) + j), t)
    return templates + merged[:rest]


def database(templates: list) -> graspxfer.TemplateDatabase:
    db = graspxfer.TemplateDatabase()
    for t in templates:
        db.add(t)
    return db


def timing_curve(cat: list, threads: int, per_category: int) -> dict:
    objs = [np.ascontiguousarray(o.cloud) for o in sim.make_demo(seed=0, n_per_category=per_category).test_objects]
    rows = {}
    for n in SIZES:
        db = database(cat[:n])
        ex = graspxfer.recognition.Recognizer(
            db, graspxfer.recognition.RecognitionOptions(num_threads=threads, shortlist=False)
        )
        sl = graspxfer.recognition.Recognizer(db, graspxfer.recognition.RecognitionOptions(num_threads=threads))
        te, ts, agree, aligned = [], [], 0, []
        for k, Y in enumerate(objs):
            order = (ex, sl) if k % 2 == 0 else (sl, ex)  # drift in the machine's load hits both alike
            out = {}
            for r in order:
                t0 = time.perf_counter()
                out[id(r)] = r.recognize(Y)
                (te if r is ex else ts).append(time.perf_counter() - t0)
            agree += out[id(ex)].category == out[id(sl)].category
            aligned.append(out[id(sl)].aligned)
        rows[n] = (float(np.mean(te)), float(np.mean(ts)), agree, len(objs), float(np.mean(aligned)))
        print(
            f"  {n:4d} templates: exhaustive {rows[n][0]:6.2f} s  shortlist {rows[n][1]:6.2f} s "
            f"(aligned {rows[n][4]:5.1f})  same category {agree}/{len(objs)}",
            flush=True,
        )
    return rows


def classification(cat: list, per_category: int, threads: int) -> None:
    db = database(cat)
    ex = graspxfer.recognition.Recognizer(
        db, graspxfer.recognition.RecognitionOptions(num_threads=threads, shortlist=False)
    )
    sl = graspxfer.recognition.Recognizer(db, graspxfer.recognition.RecognitionOptions(num_threads=threads))
    print(f"\n2. classification, {len(db)} templates, {per_category} per category, seeds 0-3")
    print(
        f"   {'view':8s} {'objects':>7s} {'agree':>6s} {'exhaustive right':>17s} {'shortlist right':>16s} "
        f"{'aligned (mean/max)':>19s}"
    )
    for view in ("full", "partial"):
        n = agree = right_e = right_s = 0
        aligned = []
        for seed in range(4):
            for o in sim.make_demo(seed=seed, n_per_category=per_category, view=view).test_objects:
                Y = np.ascontiguousarray(o.cloud)
                a, b = ex.recognize(Y), sl.recognize(Y)
                n += 1
                agree += a.category == b.category
                right_e += a.category == o.category
                right_s += b.category == o.category
                aligned.append(b.aligned)
                if a.category != b.category:
                    print(f"   differs: seed {seed} {o.name}: exhaustive {a.category}, shortlist {b.category}")
        print(
            f"   {view:8s} {n:7d} {agree:4d}/{n:<3d} {right_e:13d}/{n:<3d} {right_s:12d}/{n:<3d} "
            f"{np.mean(aligned):12.1f}/{max(aligned)}",
            flush=True,
        )


def ray_throughput(n_per_category: int) -> None:
    print(
        f"\n3. demo seed 0, {6 * n_per_category} objects: 2 local Ray workers x 1 thread vs 1 serial worker x 1 thread"
    )
    if not batch.ray_available():
        print("   skipped: Ray not installed (pip install 'graspxfer[cluster]')")
        return
    t0 = time.perf_counter()
    serial = demo.run_demo(n_per_category=n_per_category, seed=0, threads=1)
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    ray = demo.run_demo(n_per_category=n_per_category, seed=0, executor="ray", workers=2, threads=1)
    t_ray = time.perf_counter() - t0
    same = demo.result_records(serial) == demo.result_records(ray)
    print(
        f"   serial {t_serial:6.1f} s   ray {t_ray:6.1f} s   throughput x {t_serial / t_ray:.2f} (target >= 1.7)   "
        f"identical results: {'yes' if same else 'NO'}   accuracy {100 * ray.accuracy:.1f}%   "
        f"(both include making the demo objects, on the workers for Ray; all of them in one process: "
        f"{demo_gen_seconds(n_per_category):.1f} s; bench_demo_executors.py breaks the time down)"
    )


def demo_gen_seconds(n_per_category: int) -> float:
    t0 = time.perf_counter()
    sim.make_demo(seed=0, n_per_category=n_per_category)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=2, help="threads of recognition (parts 1 and 2)")
    ap.add_argument("--curve-per-category", type=int, default=2, help="part 1: objects per category")
    ap.add_argument("--per-category", type=int, default=2, help="part 2: objects per category, seed and view")
    ap.add_argument("--ray-objects-per-category", type=int, default=20)
    ap.add_argument("--skip-curve", action="store_true")
    ap.add_argument("--skip-classification", action="store_true")
    ap.add_argument("--skip-ray", action="store_true")
    args = ap.parse_args()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    t0 = time.perf_counter()
    cat = catalogue(100)
    kinds = {}
    for t in cat:
        kinds[t.category] = kinds.get(t.category, 0) + 1
    print(
        f"catalogue: {len(cat)} templates ({', '.join(f'{k} {v}' for k, v in kinds.items())}), built in "
        f"{time.perf_counter() - t0:.0f} s; load average {load:.1f} on {os.cpu_count()} cores"
    )
    if not args.skip_curve:
        print(
            f"\n1. time per object ({6 * args.curve_per_category} demo objects, seed 0, full view), "
            f"{args.threads} threads"
        )
        rows = timing_curve(cat, args.threads, args.curve_per_category)
        e6 = rows[6][0]
        print(
            f"\n   {'templates':>9s} {'exhaustive s':>12s} {'x 6-tmpl':>8s} {'shortlist s':>11s} {'x 6-tmpl':>8s} "
            f"{'aligned':>7s} {'speed-up':>8s}"
        )
        for n, (te, ts, _agree, _total, al) in rows.items():
            print(f"   {n:9d} {te:12.2f} {te / e6:8.2f} {ts:11.2f} {ts / e6:8.2f} {al:7.1f} {te / ts:8.2f}")
        print(f"   target: shortlist at 100 templates <= 2 x the 6-template time: x {rows[100][1] / e6:.2f}")
    if not args.skip_classification:
        classification(cat, args.per_category, args.threads)
    if not args.skip_ray:
        ray_throughput(args.ray_objects_per_category)
    return 0


if __name__ == "__main__":
    sys.exit(main())
