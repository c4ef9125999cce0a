"""Times graspxfer.perception.segment on 640x480 organised scenes, pinned to one core.

Scenes: a rendered tabletop (tabletop.tabletop: 307200 valid points, four objects) and,
when ../shared is present, the PCL stereo table scene with a mug (307200 pixels, 209280 valid).
Prints the median wall time over the repeats and the median of each step. Target: <= 150 ms.

    PYTHONPATH=python python benchmarks/bench_segment.py [--repeats 21]
"""
from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from graspxfer import io, perception  # noqa: E402
from graspxfer.sim import tabletop

REAL = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "real"


def bench(name: str, points: np.ndarray, config: perception.SegmentationConfig, repeats: int) -> None:
    perception.segment(points, config)  # warm-up
    walls, steps = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = perception.segment(points, config)
        walls.append(time.perf_counter() - t0)
        steps.append([s.seconds for s in r.steps])
    med = np.median(np.array(steps), axis=0) * 1e3
    per_step = ", ".join(f"{s.name} {m:.1f}" for s, m in zip(r.steps, med) if s.name != "input")
    print(f"{name}: {points.shape[0]} points ({int(np.isfinite(points).all(axis=1).sum())} valid) -> "
          f"{len(r.objects)} objects; median {1e3 * np.median(walls):.1f} ms, min {1e3 * np.min(walls):.1f} ms "
          f"over {repeats} runs\n    steps (median ms): {per_step}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=21)
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        cpu = sorted(os.sched_getaffinity(0))[0]
        os.sched_setaffinity(0, {cpu})
        print(f"pinned to CPU {cpu}; OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}; load average "
              f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    config = perception.SegmentationConfig()
    print("settings:", config)
    scene = tabletop.tabletop()
    bench("synthetic tabletop 640x480", scene.points, config, args.repeats)
    stereo = REAL / "scenes" / "pcl_table_scene_mug_stereo_textured.pcd"
    if stereo.exists():
        data = io.read_cloud_data(stereo, keep_invalid=True)
        bench("PCL stereo mug scene 640x480", data.points, config, args.repeats)
    else:
        print(f"(no {stereo}; real scene skipped)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
