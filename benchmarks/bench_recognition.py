"""Recognition + grasp transfer speed: a 1000-point object against 6 templates (target <= 0.4 s
median on 2 cores).

The six templates are the synthetic categories of benchmarks/synthetic.py (1000 points, 3 taught
grasps each); the object is an independent 1000-point scan of one of them at a random yaw, upside
down every other run. Prints the median wall time, the CPU time (all threads), the load average
(the machine may be shared: wall time on a busy machine overstates the cost) and the breakdown of
each template's alignment by stage, and, side by side in the same runs, the wall time without the
intrinsic (canonical-form) score (RecognitionOptions.intrinsic_weight = 0) and the ratio.

    PYTHONPATH=python python benchmarks/bench_recognition.py [--runs 21] [--threads 2]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import graspxfer  # noqa: E402
import synthetic as S  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=21)
    ap.add_argument("--threads", type=int, default=2, help="templates aligned in parallel")
    ap.add_argument("--points", type=int, default=1000)
    args = ap.parse_args()

    db = graspxfer.TemplateDatabase()
    for k, (name, shape) in enumerate(S.SHAPES.items()):
        X = shape(args.points, seed=1)
        X = X - X.mean(axis=0)
        grasps = [graspxfer.Grasp(f"g{i}", T, 0.03) for i, T in enumerate(S.surface_grasps(X, 3, seed=k))]
        db.add(graspxfer.Template(name, name, X, None, grasps))
    names = list(S.SHAPES)
    rng = np.random.default_rng(0)
    options = graspxfer.recognition.RecognitionOptions(num_threads=args.threads)
    plain = graspxfer.recognition.RecognitionOptions(num_threads=args.threads, intrinsic_weight=0.0)
    plain_walls = []

    walls, cpus, correct = [], [], 0
    stages = np.zeros(5)  # coarse, fine, nonrigid, score, total: summed over templates, per run
    transfer_s = []
    hyp = 0
    for run in range(args.runs + 1):
        name = names[run % len(names)]
        R = S.rot_z(rng.uniform(0, 2 * np.pi)) @ (S.rot_x(np.pi) if run % 2 else np.eye(3))
        Y0 = S.SHAPES[name](args.points, seed=100 + run)
        Y = (Y0 - Y0.mean(axis=0)) @ R.T + rng.uniform(-0.3, 0.3, 3)
        if run % 2:  # the peer first every other run, so drift in the machine's load hits both alike
            p0 = time.perf_counter()
            graspxfer.recognition.recognize(Y, db, plain)
            plain_wall = time.perf_counter() - p0
        w0, c0 = time.perf_counter(), time.process_time()
        res = graspxfer.recognition.recognize(Y, db, options)
        t1 = time.perf_counter()
        moved = graspxfer.transfer.transfer_grasps(db[res.template_index].grasps, res.warp)
        w1, c1 = time.perf_counter(), time.process_time()
        if not run % 2:
            p0 = time.perf_counter()
            graspxfer.recognition.recognize(Y, db, plain)
            plain_wall = time.perf_counter() - p0
        if run == 0:
            continue  # warm-up
        assert len(moved) == 3
        walls.append(w1 - w0)
        plain_walls.append(plain_wall)
        cpus.append(c1 - c0)
        transfer_s.append(w1 - t1)
        correct += res.category == name
        for s in res.scores:
            a = s.alignment
            stages += [a.seconds_coarse, a.seconds_fine, a.seconds_nonrigid, a.seconds_score, a.seconds]
            hyp = a.hypotheses
    n = len(walls)
    stages /= n
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"recognition + transfer, {args.points}-point object vs {len(db)} templates, {args.threads} threads, {n} runs"
    )
    print(f"  median wall   {np.median(walls) * 1000:7.1f} ms   (min {np.min(walls) * 1000:.1f}, target <= 400)")
    print(
        f"  median CPU    {np.median(cpus) * 1000:7.1f} ms   (all threads; / {args.threads} = "
        f"{np.median(cpus) / args.threads * 1000:.1f} ms if the cores were free)"
    )
    print(
        f"  without the intrinsic score {np.median(plain_walls) * 1000:7.1f} ms median recognition "
        f"(with it: x {np.median(np.array(walls) / np.array(plain_walls)):.2f}, median of per-run ratios)"
    )
    print(f"  load average  {load:7.2f}      (on {os.cpu_count()} cores)")
    print(f"  correct       {correct}/{n}")
    print("  per run, summed over the templates (single-threaded CPD each):")
    print(f"    coarse hypotheses ({hyp} per template) {stages[0] * 1000:7.1f} ms")
    print(f"    rigid refinement                    {stages[1] * 1000:7.1f} ms")
    print(f"    non-rigid CPD                       {stages[2] * 1000:7.1f} ms")
    print(f"    D on full clouds (kd-trees)         {stages[3] * 1000:7.1f} ms")
    print(
        f"    alignment total                     {stages[4] * 1000:7.1f} ms  ({stages[4] / len(db) * 1000:.1f} ms per template)"
    )
    print(f"  transfer of 3 grasps                  {np.median(transfer_s) * 1e6:7.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
