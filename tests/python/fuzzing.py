"""Deterministic mutation fuzzing of graspxfer's file readers and argument checks.

One entry point for the CI suite (tests/python/test_fuzz.py) and the long run (scripts/fuzz.sh):

- ``make_seeds(folder)`` writes the seed corpus with the library's own writers (PCD ascii,
  binary and binary_compressed; PLY clouds and meshes; OBJ; template databases; planner configs
  in JSON and YAML) plus hand-written files in the style of other tools (Open3D, Blender, PCL's
  organised clouds) and the shipped robot URDF.
- ``make_case(seed, i)`` picks a seed file and a chain of mutations, reproducibly from (seed, i).
- ``run(cases, ...)`` runs the cases in child processes (``python fuzzing.py worker``), a batch
  per child, each case under a watchdog, and classifies every case: ``ok`` (accepted),
  ``rejected`` (graspxfer.FileFormatError / ConfigError, or ValueError / TypeError for arguments),
  ``wrong-type`` (any other exception), ``crash`` (the child died), ``hang`` (watchdog),
  ``lost`` (a save removed a file the library did not write).

The case material lives beside this file: the seed corpus in fuzz_cases_seeds.py, the byte
mutations in fuzz_cases_mutations.py and the API-misuse cases in fuzz_cases_api.py. Their names
are imported here too, so ``fuzzing.<name>`` keeps working for every name this module had.

Run ``python fuzzing.py run N SEED`` for a summary; scripts/fuzz.sh wraps it.
"""

from __future__ import annotations

import json
import os
import queue
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

# Re-exported: every name fuzzing.py defined before the split stays importable from it.
from fuzz_cases_api import API_CASES, LostFile, _api_case
from fuzz_cases_mutations import INSERTIONS, INTERESTING_NUMBERS, KEYWORDS, _positions, mutate  # noqa: F401
from fuzz_cases_seeds import ARM_URDF, MANIFEST, _box_cloud, _normals_of, make_seeds  # noqa: F401

HERE = Path(__file__).resolve().parent

# ---------------------------------------------------------------------------------- cases


@dataclass
class Case:
    index: int
    kind: str  # "file" or "api"
    seed: str = ""  # seed path (file or database folder) for "file"; API case name for "api"
    ops: int = 0
    rng_key: str = ""


def make_case(seeds: list[str], seed: int, i: int) -> Case:
    rng = random.Random(f"{seed}:{i}")
    key = f"{seed}:{i}:m"
    if rng.random() < 0.06:
        return Case(i, "api", rng.choice(API_CASES), 0, key)
    return Case(i, "file", rng.choice(seeds), rng.choice([1, 1, 1, 2, 2, 3, 5]), key)


def _apply_mutations(data: bytes, case: Case) -> bytes:
    rng = random.Random(case.rng_key)
    for _ in range(case.ops):
        data = mutate(data, rng)
    return data


def _user_files(db: Path) -> set[str]:
    """Files in a database folder save() must never delete: all but its own generated clouds."""
    import re

    gen = re.compile(r"^[A-Za-z0-9_-]{1,64}-[0-9a-f]{8}(-\d+)?\.pcd$")
    return {p.name for p in db.iterdir() if not gen.match(p.name) and not p.name.startswith(".")}


def run_one(case: Case, work: Path) -> str:
    """Runs one case in this process; returns 'ok', 'rejected' or 'wrong-type: ...', or raises LostFile."""
    import graspxfer

    allowed = (graspxfer.FileFormatError, graspxfer.ConfigError)
    try:
        if case.kind == "api":
            try:
                _api_case(case.seed, work, random.Random(case.rng_key))
            except (ValueError, TypeError) as e:
                if type(e).__name__ == "UnicodeDecodeError":
                    raise
                return "rejected"
            return "ok"
        seed = Path(case.seed)
        if seed.is_dir():
            db = work / "db"
            shutil.copytree(seed, db)
            rng = random.Random(case.rng_key + "f")
            files = sorted(p.name for p in db.iterdir())
            target = db / (MANIFEST if rng.random() < 0.7 else rng.choice(files))
            target.write_bytes(_apply_mutations(target.read_bytes(), case))
            before = _user_files(db)
            loaded = graspxfer.TemplateDatabase.load(db)
            loaded.save(db)
            lost = before - {p.name for p in db.iterdir()}
            if lost:
                raise LostFile(f"save removed {sorted(lost)}")
            graspxfer.TemplateDatabase.load(db)
            return "ok"
        data = _apply_mutations(seed.read_bytes(), case)
        target = work / seed.name
        target.write_bytes(data)
        ext = seed.suffix
        if ext in (".pcd",):
            graspxfer.io.read_cloud_data(target, keep_invalid=(case.index % 2 == 0))
        elif ext == ".ply":
            if "mesh" in seed.name or "faces" in seed.name:
                graspxfer.io.read_mesh(target)
            else:
                graspxfer.io.read_cloud_data(target)
        elif ext in (".obj", ".stl"):
            graspxfer.io.read_mesh(target)
        elif seed.name.startswith("intrinsics"):
            graspxfer.io.read_intrinsics(target)
            graspxfer.io.read_camera_matrix(target)
        elif ext == ".png" and seed.name.startswith("rgb"):
            graspxfer.io.read_rgb(target)
        elif ext == ".png":
            d = graspxfer.io.read_depth(target)
            graspxfer.io.cloud_from_depth(d, [[50.0, 0, 4], [0, 50.0, 3], [0, 0, 1]])
        elif ext in (".npy", ".npz"):
            if seed.name.startswith("frame"):
                graspxfer.io.read_depth_cloud(target)
            else:
                graspxfer.io.read_depth_cloud(target, [[50.0, 0, 4], [0, 50.0, 3], [0, 0, 1]])
        elif ext in (".json", ".yaml", ".yml"):
            cfg = graspxfer.PlannerConfig.load(target)
            cfg.validate()
        elif ext == ".urdf" and seed.name == "arm.urdf":
            # its mesh beside it, mutated or not
            link = seed.parent / "link.stl"
            if link.is_file():
                (work / "link.stl").write_bytes(
                    link.read_bytes() if case.index % 3 else _apply_mutations(link.read_bytes(), case)
                )
            robot = graspxfer.Robot.from_urdf(
                target, "base", "l2", simplification="capsule" if case.index % 2 else "none"
            )
            import numpy as np

            scene = graspxfer.arm.ArmScene(graspxfer.arm.ArmModel(robot), table_plane=np.array([0, 0, 1, 0.0]))
            scene.check(np.zeros(robot.dof))
        elif ext == ".urdf":
            robot = graspxfer.Robot.from_urdf(target, "base_link", "tool0")
            if robot.has_link_geometry and case.index % 4 == 0:
                import numpy as np

                graspxfer.arm.ArmScene(graspxfer.arm.ArmModel(robot)).check(np.zeros(robot.dof))
        return "ok"
    except allowed:
        return "rejected"
    except LostFile:
        raise
    except Exception as e:  # noqa: BLE001 - the point is to classify everything
        msg = str(e).replace("\n", " ")[:200]
        return f"wrong-type: {type(e).__name__}: {msg}"


def worker(seed_dir: str, seed: int, start: int, stop: int) -> None:
    """Child process: runs cases [start, stop), printing BEGIN/END lines the parent watches."""
    # Memory cap (not under ASan, which reserves huge address ranges): runaway growth becomes a
    # MemoryError, i.e. a wrong-type failure, instead of taking the machine down.
    if "asan" not in os.environ.get("LD_PRELOAD", ""):
        try:
            import resource

            cap = int(os.environ.get("GRASPXFER_FUZZ_MEM", str(4 << 30)))
            resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
        except (ImportError, ValueError, OSError):
            pass
    import graspxfer  # noqa: F401 - imported before the first case is timed

    seeds = sorted(json.loads((Path(seed_dir) / "seeds.json").read_text()))
    out = sys.stdout
    for i in range(start, stop):
        case = make_case(seeds, seed, i)
        out.write(f"BEGIN {i}\n")
        out.flush()
        work = Path(tempfile.mkdtemp(prefix="gxfz"))
        try:
            try:
                result = run_one(case, work)
            except LostFile as e:
                result = f"lost: {e}"
        finally:
            shutil.rmtree(work, ignore_errors=True)
        out.write(f"END {i} {result}\n")
        out.flush()


# ---------------------------------------------------------------------------------- parent


@dataclass
class Summary:
    cases: int = 0
    ok: int = 0
    rejected: int = 0
    crash: list = field(default_factory=list)
    hang: list = field(default_factory=list)
    wrong_type: list = field(default_factory=list)
    lost: list = field(default_factory=list)

    def failures(self) -> list:
        return self.crash + self.hang + self.wrong_type + self.lost

    def line(self) -> str:
        return (
            f"cases {self.cases}: ok {self.ok}, rejected {self.rejected}, crash {len(self.crash)}, "
            f"hang {len(self.hang)}, wrong-type {len(self.wrong_type)}, lost {len(self.lost)}"
        )


def _describe(seeds: list[str], seed: int, i: int) -> str:
    c = make_case(seeds, seed, i)
    return f"case {i} ({c.kind} {Path(c.seed).name} x{c.ops}, seed {seed})"


def _run_batch(
    seed_dir: str, seeds: list[str], seed: int, start: int, stop: int, timeout: float, summary: Summary, env: dict
) -> None:
    i = start
    while i < stop:
        errors = tempfile.TemporaryFile()
        proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "worker", seed_dir, str(seed), str(i), str(stop)],
            stdout=subprocess.PIPE,
            stderr=errors,
            env=env,
            text=True,
        )

        def stderr_tail(f=errors) -> str:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 1500))
            return f.read().decode("utf-8", "replace").strip().replace("\n", "\n    ")

        lines: queue.Queue = queue.Queue()

        def pump(p=proc, q=lines):
            for ln in p.stdout:
                q.put(ln)
            q.put(None)

        threading.Thread(target=pump, daemon=True).start()
        current = None
        deadline = time.monotonic() + 60.0  # start-up (import) allowance
        restarted_at = None
        while True:
            try:
                ln = lines.get(timeout=max(0.05, deadline - time.monotonic()))
            except queue.Empty:
                ln = ""
            if ln is None:  # the child exited
                proc.wait()
                if current is not None:
                    summary.cases += 1
                    summary.crash.append(
                        f"{_describe(seeds, seed, current)}: exit {proc.returncode}\n    " + stderr_tail()
                    )
                    restarted_at = current + 1
                break
            if ln == "":
                if time.monotonic() >= deadline:
                    proc.kill()
                    proc.wait()
                    if current is not None:
                        summary.cases += 1
                        summary.hang.append(f"{_describe(seeds, seed, current)}: over {timeout:g} s")
                        restarted_at = current + 1
                    else:
                        restarted_at = i  # never started: try again once
                        raise RuntimeError("fuzz worker did not start")
                    break
                continue
            parts = ln.rstrip("\n").split(" ", 2)
            if parts[0] == "BEGIN":
                current = int(parts[1])
                deadline = time.monotonic() + timeout
            elif parts[0] == "END":
                k = int(parts[1])
                result = parts[2] if len(parts) > 2 else ""
                summary.cases += 1
                if result == "ok":
                    summary.ok += 1
                elif result == "rejected":
                    summary.rejected += 1
                elif result.startswith("lost"):
                    summary.lost.append(f"{_describe(seeds, seed, k)}: {result}")
                else:
                    summary.wrong_type.append(f"{_describe(seeds, seed, k)}: {result}")
                current = None
                deadline = time.monotonic() + timeout
        errors.close()
        if restarted_at is None:
            break
        i = restarted_at


def run(n: int, seed: int, jobs: int = 2, timeout: float = 10.0, seed_dir: str | None = None, progress=None) -> Summary:
    """Runs cases 0..n-1 of `seed` over `jobs` parallel child processes."""
    own = seed_dir is None
    if own:
        seed_dir = tempfile.mkdtemp(prefix="gxseeds")
        seeds = make_seeds(seed_dir)
        (Path(seed_dir) / "seeds.json").write_text(json.dumps(seeds))
    seeds = sorted(json.loads((Path(seed_dir) / "seeds.json").read_text()))
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    summaries = [Summary() for _ in range(jobs)]
    bounds = [(n * k // jobs, n * (k + 1) // jobs) for k in range(jobs)]
    chunk = 500
    try:

        def lane(k):
            a, b = bounds[k]
            for s in range(a, b, chunk):
                _run_batch(seed_dir, seeds, seed, s, min(b, s + chunk), timeout, summaries[k], env)
                if progress:
                    progress(min(b, s + chunk) - a, b - a, k)

        threads = [threading.Thread(target=lane, args=(k,)) for k in range(jobs)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        if own:
            shutil.rmtree(seed_dir, ignore_errors=True)
    total = Summary()
    for s in summaries:
        total.cases += s.cases
        total.ok += s.ok
        total.rejected += s.rejected
        total.crash += s.crash
        total.hang += s.hang
        total.wrong_type += s.wrong_type
        total.lost += s.lost
    return total


def main(argv: list[str]) -> int:
    if argv and argv[0] == "worker":
        worker(argv[1], int(argv[2]), int(argv[3]), int(argv[4]))
        return 0
    if argv and argv[0] == "run":
        n = int(argv[1]) if len(argv) > 1 else 20000
        seed = int(argv[2]) if len(argv) > 2 else int(time.time())
        jobs = int(os.environ.get("GRASPXFER_FUZZ_JOBS", "2"))
        timeout = float(os.environ.get("GRASPXFER_FUZZ_TIMEOUT", "10"))
        t0 = time.monotonic()
        print(f"fuzzing {n} cases, seed {seed}, {jobs} jobs, {timeout:g} s per case", flush=True)
        s = run(n, seed, jobs=jobs, timeout=timeout)
        for kind, items in (("CRASH", s.crash), ("HANG", s.hang), ("WRONG-TYPE", s.wrong_type), ("LOST", s.lost)):
            for it in items:
                print(f"{kind} {it}")
        print(s.line() + f" ({time.monotonic() - t0:.0f} s)")
        return 1 if s.failures() else 0
    print("usage: fuzzing.py run [N] [SEED]", file=sys.stderr)
    return 2


if __name__ == "__main__":
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    sys.exit(main(sys.argv[1:]))
