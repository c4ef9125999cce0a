"""Recognition on real object models (../shared/data/real/objects; skipped when absent).

One template per category is sampled from a real mesh; every other real object is sampled
independently, turned to random yaws (and upside down every other time), classified against the
templates, and the confusion matrix and accuracy are printed. When the wrench and clamp templates
are workshop models, their human grasp (GRASP_WRT_MESH) is taught on the template and transferred
to the other instances; the distance to each instance's own human grasp is printed for reference
(two people's grasps on two different tools need not coincide).

    PYTHONPATH=python python benchmarks/eval_real_objects.py [--yaws 10] [--points 1000] [--seed 0]

Meshes are read and sampled with graspxfer.io; *_mesh_mm.ply files are in millimetres.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path
from typing import Optional

import numpy as np

import graspxfer

ROOT = Path(__file__).resolve().parents[1]
REAL = ROOT / ".." / "shared" / "data" / "real" / "objects"

# category -> template file (one per category); every other file in objects/ is a test object.
TEMPLATES = {
    "cups": "cups/ycb_065-e_cups.obj",
    "wrenches": "wrenches/workshop_adjustable_wrench_mesh_mm.ply",
    "clamps": "clamps/workshop_clamp_mesh_mm.ply",
    "pliers": "pliers/workshop_pliers_mesh_mm.ply",
}


# ------------------------------------------------------------------ meshes


def read_mesh(path: Path) -> graspxfer.io.Mesh:
    return graspxfer.io.read_mesh(str(path), scale=1e-3 if path.name.endswith("_mm.ply") else 1.0)


def sample_surface(mesh: graspxfer.io.Mesh, n: int, rng: np.random.Generator) -> np.ndarray:
    return graspxfer.io.sample_surface(mesh, n, seed=int(rng.integers(1 << 31)))


def human_grasp(mesh: Path) -> Optional[np.ndarray]:
    """GRASP_WRT_MESH of a workshop tool (4x4, metres, mesh frame scaled to metres)."""
    yaml = mesh.with_name(mesh.name.replace("_mesh_mm.ply", "_inertia.yaml"))
    if not yaml.exists():
        return None
    text = yaml.read_text()
    m = re.search(r"GRASP_WRT_MESH:\s*(\[\[.*?\]\])", text, re.S)
    if not m:
        return None
    T = np.array(eval(m.group(1), {"__builtins__": {}}), float)  # a literal list of lists
    return T


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


FLIP = np.diag([1.0, -1.0, -1.0])  # half turn about x: upside down


# ------------------------------------------------------------------ evaluation


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--yaws", type=int, default=10, help="random poses per test object (every other one flipped)")
    ap.add_argument("--points", type=int, default=1000, help="points sampled per template and per object")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=0)
    for weight in ("shape_weight", "intrinsic_weight"):
        flag = "--" + weight.replace("_", "-")
        ap.add_argument(
            flag, type=float, default=None, help=f"RecognitionOptions.{weight} (default: the library default)"
        )
    args = ap.parse_args(argv)
    if not REAL.is_dir():
        print(f"skipped: {REAL} is absent")
        return 0
    rng = np.random.default_rng(args.seed)

    db = graspxfer.TemplateDatabase()
    taught: dict[str, np.ndarray] = {}
    for cat, rel in TEMPLATES.items():
        path = REAL / rel
        X = sample_surface(read_mesh(path), args.points, rng)
        centre = X.mean(axis=0)
        grasps = []
        G = human_grasp(path)
        if G is not None:
            G = G.copy()
            G[:3, 3] -= centre
            grasps.append(graspxfer.Grasp("human", G, 0.04, ["source: GRASP_WRT_MESH"]))
            taught[cat] = G
        db.add(graspxfer.Template(cat, path.stem, X - centre, None, grasps))
        print(f"template {cat:9s} {path.name:45s} {len(X)} points, {len(grasps)} grasp(s)")

    tests = sorted(
        p
        for p in REAL.glob("*/*")
        if p.suffix in (".obj", ".ply")
        and not p.name.endswith("_points_m.ply")
        and str(p.relative_to(REAL)) not in TEMPLATES.values()
    )
    cats = list(TEMPLATES)
    labels = cats + ["unknown"]
    conf = np.zeros((len(cats), len(labels)), int)
    conf_nonrigid = np.zeros((len(cats), len(cats)), int)  # argmin of the composed-warp D instead
    best_scores: list[float] = []
    times: list[float] = []
    transfer_lines: list[str] = []
    options = graspxfer.recognition.RecognitionOptions(num_threads=args.threads)
    if args.shape_weight is not None:
        options.shape_weight = args.shape_weight
    if args.intrinsic_weight is not None:
        options.intrinsic_weight = args.intrinsic_weight
    for path in tests:
        cat = path.parent.name
        mesh = read_mesh(path)
        G_own = human_grasp(path)
        row = []
        for k in range(args.yaws):
            R = rot_z(rng.uniform(0, 2 * np.pi)) @ (FLIP if k % 2 else np.eye(3))
            t = rng.uniform(-0.3, 0.3, 3)
            Y0 = sample_surface(mesh, args.points, rng)
            Y = Y0 @ R.T + t
            t0 = time.perf_counter()
            res = graspxfer.recognition.recognize(Y, db, options)
            times.append(time.perf_counter() - t0)
            conf[cats.index(cat), labels.index(res.category)] += 1
            alt = int(np.argmin([s.dissimilarity for s in res.scores]))
            conf_nonrigid[cats.index(cat), cats.index(res.scores[alt].category)] += 1
            best_scores.append(res.normalized_score)
            row.append(res.category)
            if k == 0 and res.category == cat and cat in taught and G_own is not None:
                moved = graspxfer.transfer.transfer_grasps(db[res.template_index].grasps, res.warp)[0]
                own = G_own[:3, 3] @ R.T + t
                transfer_lines.append(
                    f"  {path.name:45s} transferred human grasp lands {1000 * np.linalg.norm(moved.grasp.position - own):.0f} mm "
                    f"from its own human grasp (distortion {moved.distortion:.2f})"
                )
        print(f"{path.relative_to(REAL)!s:50s} -> {' '.join(r[:5] for r in row)}")

    print("\nconfusion matrix (rows: true category, columns: predicted)")
    print(" " * 10 + "".join(f"{lab:>9s}" for lab in labels))
    for i, c in enumerate(cats):
        if conf[i].sum():
            print(f"{c:10s}" + "".join(f"{x:9d}" for x in conf[i]))
    total = conf.sum()
    correct = sum(conf[i, i] for i in range(len(cats)))
    print(
        f"\naccuracy {correct}/{total} = {correct / total:.3f}  ({len(tests)} objects x {args.yaws} poses; "
        f"{len(db)} templates; criterion {options.criterion.name}; median recognition {np.median(times) * 1000:.0f} ms)"
    )
    print(
        f"best normalized score: median {np.median(best_scores):.3f}, max {np.max(best_scores):.3f} "
        f"(unknown above {options.unknown_threshold})"
    )
    alt_correct = int(np.trace(conf_nonrigid))
    print(
        f"for comparison, ranking by the composed-warp D (Criterion.nonrigid): {alt_correct}/{total} = "
        f"{alt_correct / total:.3f}"
    )
    for i, c in enumerate(cats):
        if conf_nonrigid[i].sum():
            print(f"{c:10s}" + "".join(f"{x:9d}" for x in conf_nonrigid[i]))
    if transfer_lines:
        print("grasp transfer (first pose of each instance):")
        print("\n".join(transfer_lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
