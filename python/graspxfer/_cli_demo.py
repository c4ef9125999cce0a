"""graspxfer demo: the paper's experiment on the built-in data, with a report and the tables of
the paper to compare against. Split from cli.py."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ._cli_common import (
    _executor_args,
    _non_negative,
    _print_table,
    _progress,
    _write_json,
    add_gripper_args,
    add_subcommand,
)
from ._cli_sim import _sim_args, _sim_options


def add_parser(sub) -> None:
    """Adds ``graspxfer demo`` to `sub`: the test set, the recognition weights, physics, the gripper, the executor."""
    d = add_subcommand(sub, "demo", run, help="the paper's experiment on the built-in data; writes a report")
    d.add_argument("--objects-per-category", type=int, default=20, help="test objects per category (default 20)")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--view", choices=["full", "stereo", "partial"], default="full", help="simulated sensor view")
    d.add_argument("--out", default="reports/demo", help="report folder (default reports/demo)")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    d.add_argument(
        "--shape-weight",
        type=_non_negative,
        default=None,
        metavar="W",
        help="weight of the local-shape term in recognition (RecognitionOptions.shape_weight; "
        "default: the library's, 0 = registration alone)",
    )
    d.add_argument(
        "--intrinsic-weight",
        type=_non_negative,
        default=None,
        metavar="W",
        help="weight of the canonical-form (bending-invariant) score in recognition "
        "(RecognitionOptions.intrinsic_weight; default: the library's, 0 = the warp's residual alone)",
    )
    d.add_argument(
        "--physics",
        action="store_true",
        help="execute each chosen grasp in physics (graspxfer.sim, needs pip install 'graspxfer[sim]')",
    )
    add_gripper_args(d, urdf=False)
    _sim_args(d)
    _executor_args(d)


def run(args) -> int:
    from . import demo

    out = Path(args.out)
    print(
        f"graspxfer demo: {args.objects_per_category} objects per category, seed {args.seed}, view {args.view}",
        file=sys.stderr,
    )
    res = demo.run_demo(
        n_per_category=args.objects_per_category,
        seed=args.seed,
        view=args.view,
        report_dir=out,
        progress=None if args.quiet else _progress,
        shape_weight=args.shape_weight,
        intrinsic_weight=args.intrinsic_weight,
        physics=args.physics,
        sim_options=_sim_options(args) if args.physics else None,
        executor=args.executor,
        workers=args.workers,
        ray_address=args.ray_address,
        threads=args.threads,
        gripper=args.gripper,
    )
    if args.json:
        _write_json(
            args.json,
            {
                "command": "demo",
                "seed": args.seed,
                "view": args.view,
                "accuracy": res.accuracy,
                "executable_rate": res.executable_rate,
                "physics_rate": res.physics_rate,
                "objects": demo.result_records(res),
            },
        )
    print("\nClassification (rows: true, columns: predicted)")
    _print_table(
        ["true \\ predicted", *res.categories, "unknown"],
        [[c, *res.confusion[i].tolist()] for i, c in enumerate(res.categories)],
    )
    print(f"\naccuracy {100 * res.accuracy:.2f}%  (paper: 94.17%)   executable grasps {100 * res.executable_rate:.1f}%")
    median_total = float(np.median([r.timings.get("total", 0.0) for r in res.objects])) if res.objects else 0.0
    print("\nTargets")
    _print_table(
        ["measure", "value", "target", "met"],
        [
            [
                "classification accuracy",
                f"{100 * res.accuracy:.1f}%",
                ">= 99%",
                "yes" if res.accuracy >= 0.99 else "no",
            ],
            [
                "objects with an executable grasp",
                f"{100 * res.executable_rate:.1f}%",
                ">= 95%",
                "yes" if res.executable_rate >= 0.95 else "no",
            ],
            [
                "median time per object",
                f"{1e3 * median_total:.0f} ms",
                "<= 500 ms",
                "yes" if median_total <= 0.5 else "no",
            ],
        ],
    )
    print("\nPer category (Table II)")
    _print_table(*demo.category_table(res))
    if res.physics_rate is not None:
        _print_physics_summary(demo, res)
    if res.example is not None:
        print(f"\nTransferred grasps of {res.example['object'].name} (Table I)")
        _print_table(*demo.quality_table(res.example["plan"]))
    print("\nTime per stage")
    _print_table(*demo.timing_table(res))
    print(f"\nreport: {res.report}")
    return 0


def _print_physics_summary(demo, res) -> None:
    print("\nGrasp execution in physics (graspxfer.sim; paper, real robot: 18.8/20)")
    _print_table(*demo.physics_table(res))
    secs = [r.physics_seconds for r in res.objects if r.physics_seconds > 0]
    cpu = [r.physics_cpu_seconds for r in res.objects if r.physics_seconds > 0] or [0.0]
    print(
        f"\ngrasp success {100 * res.physics_rate:.1f}% = {20 * res.physics_rate:.1f}/20 (paper 18.8/20); "
        f"per simulated grasp: CPU time median {float(np.median(cpu)):.2f} s, p90 {float(np.percentile(cpu, 90)):.2f} s; "
        f"wall time median {float(np.median(secs)) if secs else 0.0:.2f} s"
    )
