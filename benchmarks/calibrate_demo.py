"""The demo categories' rigid-coverage floors (Template.min_rigid_coverage), from example parts.

A category taught from one part cannot know how far its other parts bend or articulate; the
demo's generator can show it some: n parts per category from a calibration seed that no test,
benchmark or demo run uses (1000 by default), seen partially and whole, through
graspxfer.recognition.calibrate_rigid_coverage (the least rigid coverage of the template's fit to any of
them, less the margin). The floors printed are what graspxfer.sim.dataset.RIGID_COVERAGE_FLOOR
holds (rounded down to 0.01), so that the demo's templates carry them without recomputing.

    python benchmarks/calibrate_demo.py [--seed 1000] [--n 60] [--margin 0.1]
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Optional

import numpy as np

import graspxfer as gx
from graspxfer import sim
from graspxfer.demo import demo_config


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--n", type=int, default=60, help="example parts per category and view")
    ap.add_argument("--margin", type=float, default=0.1)
    args = ap.parse_args(argv)
    floors: dict[str, float] = {}
    for view in ("partial", "full"):
        d = sim.make_demo(seed=args.seed, n_per_category=args.n, view=view)
        options = demo_config(d.T_camera_table).recognition
        for spec in d.templates:
            t = spec.template
            clouds = [np.ascontiguousarray(o.cloud) for o in d.test_objects if o.category == spec.category]
            cov = gx.recognition.calibrate_rigid_coverage(t, clouds, options, args.margin)
            floors[spec.category] = min(floors.get(spec.category, 1.0), t.min_rigid_coverage)
            print(
                f"{view:7s} {spec.category:16s} rigid coverage min {min(cov):.3f} median {np.median(cov):.3f} "
                f"-> floor {t.min_rigid_coverage:.3f}",
                flush=True,
            )
    print(
        "RIGID_COVERAGE_FLOOR = {"
        + ", ".join(f'"{c}": {math.floor(100 * v) / 100:.2f}' for c, v in floors.items())
        + "}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
