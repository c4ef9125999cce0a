"""Clearing physics piles (issue 29): plan on the camera's view, execute the chosen grasp in
physics, take the picked object away, let the rest settle, look again, repeat
(graspxfer.sim.clearing.clear_pile).

Piles as segment_piles.py makes them: seed s drops 10 + s % 6 meshes over a 24 cm square of the
table (the demo's objects, two of each category, and the 26 real meshes of ../shared/data/real
when it is there; --no-real: the demo's only), camera 0.7 m away, tilted 20 degrees, 640 x 480,
pile_scene's sensor model. The planner is test_pile.py's: the demo templates (sim.make_demo(seed
0)), demo.demo_config(T_camera_table = the pile's T_camera_world), the FANUC LR Mate 200iD/7L,
library defaults otherwise (prefer_accessible, avoid_other_objects).

Per attempt (at most objects + 3, --max-attempts; the clearing stops after 3 failed attempts in a
row, --max-failures, when nothing is planned, or when the table is empty): plan_scene on the
current render; once an attempt has failed, the best plan (the planner's own rule, every object
planned) whose segment's centroid is over 3 cm from every failed attempt's (clear_pile's
retry_elsewhere; --avoid-by grasp: the grasp's position instead of the centroid;
--no-retry-elsewhere: always the planner's choice and 2 failures in a row end it, the clearing
before the option); the grasp is on the pile object with the most surface between the pads
(clearing.between_fingers; "two objects between the fingers" when a second one has a quarter as
much), with nothing between them on the one whose label covers most of the chosen segment's
points; it fails "grasp on the table" when that is the table, "collided with a neighbour" when the gripper's boxes (opened for the grasp, swept back along the approach
by the simulator's 10 cm backoff) reach more than 2 mm into another pile object's surface;
otherwise that object alone is simulated at its settled pose (sim.Simulator, the pile's density
400 kg/m^3 and friction 0.8, the planner's gripper; --strict: SimOptions.strict()); on the table
when it stands there by itself, without the table (held where it lies until the fingers close;
the table checked geometrically) when it leans on a neighbour (settled alone it would move more
than 3 mm). Its neighbours are not in the grasp's physics (planning avoids them; the box test
above stands in for them). Held through the lift and shake: picked, removed, the rest settled
again in MuJoCo (what lay on it falls), re-rendered with fresh sensor noise. A failed grasp
leaves the pile as it was.

Reported per seed and per part (seeds 0-9 tuning, 10-19 evaluation, as segment_piles.py):
objects cleared / objects in the piles (clearance), picks / attempts (success per attempt),
failed attempts by reason, attempts that passed over a failed target (elsewhere: picks / such
attempts), attempts whose fingers closed on another object than most of the chosen segment's
(off the segment's object: picks / such attempts; "o" in -v), wall time.

    python benchmarks/pile_clearing.py [--seeds 0-19] [--strict] [--max-attempts N] [--max-failures N]
        [--no-retry-elsewhere] [--no-real] [--out results.json] [-v]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np

from graspxfer import sim

sys.path.insert(0, str(Path(__file__).resolve().parent))
from segment_piles import REAL, seeds  # noqa: E402  (the same piles and seed ranges)


def planner_for(scene, db, robot):
    """The Planner of test_pile.py for this pile's camera, and its gripper."""
    import graspxfer as gx
    from graspxfer import demo

    config = demo.demo_config(scene.T_camera_world)
    return gx.Planner(db, robot, config), config.gripper


def setup():
    """The demo templates' database and the robot (built once)."""
    import graspxfer as gx
    from graspxfer import demo

    d = sim.make_demo(seed=0, n_per_category=0)
    return demo.demo_database(d.templates), gx.Robot.fanuc_lr_mate_200id_7l()


def run_seed(
    seed: int,
    meshes,
    db,
    robot,
    options,
    max_attempts: Optional[int],
    verbose: bool = False,
    retry_elsewhere: bool = True,
    max_failures: Optional[int] = None,
    avoid_by: str = "segment",
):
    """One pile of segment_piles.py's recipe cleared; returns (ClearingResult, seconds making the pile)."""
    from graspxfer.sim import clearing, pile

    t0 = time.perf_counter()
    scene = pile.pile_scene(meshes, n=10 + seed % 6, seed=seed)
    made = time.perf_counter() - t0
    planner, gripper = planner_for(scene, db, robot)

    def show(a):
        if verbose:
            print(
                f"      {a.index:2d} {a.remaining:2d} left  {a.reason:26s} {a.target or '-':28s} "
                f"{a.category:16s} {a.source:11s} avoided {a.avoided}{'*' if a.exhausted else ' '}{'o' if a.off_segment else ' '} "
                f"plan {a.plan_seconds:4.1f} s  {a.message[:70]}",
                flush=True,
            )

    res = clearing.clear_pile(
        scene,
        planner,
        meshes=meshes,
        gripper=gripper,
        options=options,
        max_attempts=max_attempts,
        max_failures=max_failures,
        retry_elsewhere=retry_elsewhere,
        avoid_by=avoid_by,
        noise_seed=seed,
        progress=show,
    )
    return res, made


def totals(rows) -> dict:
    """Sums over (seed, ClearingResult) rows."""
    objects = sum(r.objects for _, r in rows)
    cleared = sum(r.cleared for _, r in rows)
    attempts = sum(len(r.attempts) for _, r in rows)
    fails: dict = {}
    for _, r in rows:
        for k, v in r.failures().items():
            fails[k] = fails.get(k, 0) + v
    lifted = sum(a.lifted for _, r in rows for a in r.attempts)
    leaning = [a for _, r in rows for a in r.attempts if a.leaning]
    elsewhere = [a for _, r in rows for a in r.attempts if a.avoided]
    off = [a for _, r in rows for a in r.attempts if a.off_segment]
    return dict(
        objects=objects,
        cleared=cleared,
        attempts=attempts,
        lifted=lifted,
        failures=fails,
        leaning_attempts=len(leaning),
        leaning_picks=sum(a.reason == "picked" for a in leaning),
        elsewhere_attempts=len(elsewhere),
        elsewhere_picks=sum(a.reason == "picked" for a in elsewhere),
        exhausted=sum(a.exhausted for _, r in rows for a in r.attempts),
        off_segment_attempts=len(off),
        off_segment_picks=sum(a.reason == "picked" for a in off),
        clearance=cleared / objects if objects else 0.0,
        success_per_attempt=cleared / attempts if attempts else 0.0,
        seconds=sum(r.seconds for _, r in rows),
    )


def fmt_failures(f: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(f.items(), key=lambda kv: -kv[1])) or "-"


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="0-19")
    ap.add_argument(
        "--strict", action="store_true", help="SimOptions.strict(): 1 s hold, shake about 3 axes, 20 mm jerk"
    )
    ap.add_argument("--max-attempts", type=int, default=None, help="per pile (default: its objects + 3)")
    ap.add_argument(
        "--no-retry-elsewhere",
        action="store_true",
        help="always the planner's choice (a failed grasp is tried again as it was; clear_pile retry_elsewhere=False)",
    )
    ap.add_argument(
        "--max-failures",
        type=int,
        default=None,
        help="failed attempts in a row that end a pile (default: clear_pile's)",
    )
    ap.add_argument(
        "--avoid-by",
        choices=("segment", "grasp"),
        default="segment",
        help="what marks a failed target (clear_pile avoid_by)",
    )
    ap.add_argument("--no-real", action="store_true", help="the demo's meshes only (not ../shared/data/real)")
    ap.add_argument("--out", default=None, help="write every attempt and the totals as JSON here")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every attempt")
    args = ap.parse_args(argv)
    if not sim.available():
        print("skipped: MuJoCo is not installed (pip install 'graspxfer[sim]')")
        return 0
    from graspxfer.sim import pile

    meshes = pile.pile_meshes(None if args.no_real or not REAL.is_dir() else str(REAL))
    options = sim.SimOptions.strict(density=400.0) if args.strict else sim.SimOptions(density=400.0)
    db, robot = setup()
    retry = not args.no_retry_elsewhere
    print(
        f"{len(meshes)} meshes; physics: {'strict' if args.strict else 'default'} SimOptions; "
        f"retry elsewhere {'on, by ' + args.avoid_by if retry else 'off'}; max failures {args.max_failures or 'default'}"
    )
    print(f"{'seed':>4s} {'part':4s} {'objects':>7s} {'cleared':>7s} {'attempts':>8s}  {'s':>5s}  stopped / failures")
    rows = {"tune": [], "eval": []}
    for s in seeds(args.seeds):
        res, made = run_seed(
            s, meshes, db, robot, options, args.max_attempts, args.verbose, retry, args.max_failures, args.avoid_by
        )
        part = "tune" if s < 10 else "eval"
        rows[part].append((s, res))
        print(
            f"{s:4d} {part:4s} {res.objects:7d} {res.cleared:7d} {len(res.attempts):8d}  {res.seconds + made:5.0f}  "
            f"{res.stopped}; {fmt_failures(res.failures())}",
            flush=True,
        )
    report = {
        "strict": args.strict,
        "retry_elsewhere": retry,
        "max_failures": args.max_failures,
        "avoid_by": args.avoid_by,
        "meshes": len(meshes),
        "parts": {},
    }
    for part, rs in rows.items():
        if not rs:
            continue
        t = totals(rs)
        report["parts"][part] = {"totals": t, "seeds": {str(s): r.to_dict() for s, r in rs}}
        print(
            f"{part}: cleared {t['cleared']}/{t['objects']} ({t['clearance']:.1%}), picks per attempt "
            f"{t['cleared']}/{t['attempts']} ({t['success_per_attempt']:.1%}), lifted {t['lifted']}, leaning "
            f"{t['leaning_picks']}/{t['leaning_attempts']}, elsewhere {t['elsewhere_picks']}/"
            f"{t['elsewhere_attempts']} (exhausted {t['exhausted']}), off the segment's object "
            f"{t['off_segment_picks']}/{t['off_segment_attempts']}; "
            f"failures: {fmt_failures(t['failures'])}; {t['seconds']:.0f} s"
        )
    plan_s = [a.plan_seconds for rs in rows.values() for _, r in rs for a in r.attempts]
    if plan_s:
        print(f"plan_scene: {np.median(plan_s):.1f} s median per attempt")
    if args.out:
        Path(args.out).write_text(json.dumps(report, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
