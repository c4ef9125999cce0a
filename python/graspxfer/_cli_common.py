"""What the ``graspxfer`` subcommands share: CliError, the argument types, the readers of the CLI's
own small files (poses, grasp lists, plans), the object and template inputs, the output writers
and the progress bar. Split from cli.py; the subcommands live in _cli_<name>.py."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Optional

import numpy as np


class CliError(Exception):
    """A user-facing error: printed as one line."""


def _progress(done: int, total: int, label: str) -> None:
    width = 30
    filled = int(width * done / max(1, total))
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {label:<16}")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _non_negative(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v >= 0.0 and np.isfinite(v)):
        raise argparse.ArgumentTypeError(f"expected a finite number >= 0, got {text!r}")
    return v


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v > 0.0 and np.isfinite(v)):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def _int_at_least(lowest: int):
    """An argparse type: a whole number >= `lowest`."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if v < lowest:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {lowest}, got {text!r}")
        return v

    return parse


_positive_int = _int_at_least(1)
_non_negative_int = _int_at_least(0)


def _print_table(headers, rows) -> None:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    for k, r in enumerate(cells):
        print(
            "  ".join(
                c.rjust(w) if k and c.replace(".", "", 1).replace("%", "").lstrip("-").isdigit() else c.ljust(w)
                for c, w in zip(r, widths)
            )
        )
        if k == 0:
            print("  ".join("-" * w for w in widths))


#: The CLI's own small files (poses, grasp lists, category maps, plans, URDFs): larger is no such file.
_MAX_SMALL_FILE = 16 << 20


def _read_small_file(path, what: str) -> bytes:
    """The bytes of one of the CLI's own input files, read once: a regular file (not a FIFO, a
    device or a folder, which would hang or never end) of at most 16 MiB. Raises CliError naming
    the file and what it was for."""
    from ._files import read_bounded

    return read_bounded(path, what, _MAX_SMALL_FILE, CliError)


def _read_small_text(path, what: str) -> str:
    try:
        return _read_small_file(path, what).decode("utf-8")
    except UnicodeDecodeError as e:
        raise CliError(f"{path}: the {what} is not UTF-8 text ({e.reason} at byte {e.start})") from None


def _matrix(
    text: Optional[str], name: str, parent: Optional[str] = None, child: Optional[str] = None
) -> Optional[np.ndarray]:
    """A 4x4 pose from 16 numbers (inline, or a .json/.txt file holding them) or from a cell's
    calibration file or transform (graspxfer.cell: an easy_handeye2 .calib, a TransformStamped or
    TFMessage .yaml, static_transform_publisher's 'x y z qx qy qz qw [frame child]'), whose frame
    names are checked against `parent` / `child` when both sides name them."""
    if text is None:
        return None
    from . import ConfigError, cell

    p = Path(text)
    want = f"{name}: expected a 4x4 matrix (16 numbers, or a .json/.txt file holding them)"
    try:
        if p.exists() or p.is_symlink():
            want = f"{name} {p}: expected a 4x4 matrix (16 numbers, row-major; a .json file holds a list of them)"
            raw = _read_small_text(p, f"{name} matrix")
            if p.suffix.lower() in (".calib", ".yaml", ".yml") or (p.suffix != ".json" and ":" in raw):
                return cell.parse_transform(raw, f"{name} {p}", parent, child).matrix
            if p.suffix != ".json" and len(raw.replace(",", " ").split()) != 16:
                return cell.parse_transform(raw, f"{name} {p}", parent, child).matrix
            values = json.loads(raw) if p.suffix == ".json" else [float(v) for v in raw.replace(",", " ").split()]
        else:
            if len(text.replace(",", " ").split()) != 16:
                return cell.parse_transform(text, name, parent, child).matrix
            values = [float(v) for v in text.replace(",", " ").split()]
        T = np.asarray(values, dtype=float).reshape(4, 4)
    except ConfigError as e:
        raise CliError(str(e)) from None
    except (ValueError, TypeError, json.JSONDecodeError) as e:
        raise CliError(f"{want}: {e}") from None
    if not np.isfinite(T).all():
        raise CliError(f"{want}: not all finite (NaN or inf)")
    return T


def _sets_key(path: str, key: str) -> bool:
    """Whether a JSON or YAML config file sets a top-level `key`."""
    import re

    try:
        text = _read_small_file(path, "config file").decode("utf-8", errors="replace")
    except CliError:
        return False
    return re.search(rf'^\s*["\']?{re.escape(key)}["\']?\s*:', text, re.MULTILINE) is not None


def _robot(args):
    from . import Robot

    if args.robot:
        return Robot.from_urdf(args.robot, args.base, args.tip)
    return Robot.fanuc_lr_mate_200id_7l()


def add_subcommand(sub, name: str, run, **kwargs) -> argparse.ArgumentParser:
    """The parser of ``graspxfer NAME``, added to `sub` (the ``graspxfer`` command's subparsers):
    `kwargs` (help, description, formatter_class) go to ``sub.add_parser``, and the parsed arguments
    carry ``func = run``, which main() calls. Each _cli_<name>.py's ``add_parser(sub)`` starts with
    it, then adds the subcommand's arguments to the parser it returns."""
    p = sub.add_parser(name, **kwargs)
    p.set_defaults(func=run)
    return p


def add_config_args(s, config_help: str, pose_help: str) -> None:
    """--config and --T-base-camera, with these help texts: the planner config file to start from
    (``args.config``) and the camera pose in the robot base frame (``args.T_base_camera``, read by
    _matrix) (plan, eval, config)."""
    s.add_argument("--config", help=config_help)
    s.add_argument("--T-base-camera", help=pose_help)


def add_robot_args(s) -> None:
    """--robot, --base, --tip: the arm's URDF and chain (teach, plan, eval)."""
    s.add_argument("--robot", help="URDF of the robot (default: the built-in FANUC LR Mate 200iD/7L)")
    s.add_argument("--base", default="base_link", help="base link of the chain (with --robot)")
    s.add_argument("--tip", default="tool0", help="tip link of the chain (with --robot)")


def add_gripper_args(s, urdf: bool = True) -> None:
    """--gripper NAME|FILE.urdf (and its links): the cell's gripper (graspxfer.grippers)."""
    from .grippers import PRESETS

    names = ", ".join(sorted(PRESETS))
    s.add_argument(
        "--gripper",
        metavar="NAME|FILE.urdf" if urdf else "NAME",
        help=f"the gripper: a preset ({names})"
        + (" or a gripper URDF" if urdf else "")
        + "; sets gripper and T_flange_grasp (after --config)",
    )
    if urdf:
        s.add_argument(
            "--gripper-links",
            nargs=3,
            metavar=("PALM", "FINGER_A", "FINGER_B"),
            help="with --gripper FILE.urdf: its palm link and the two finger links",
        )
        s.add_argument("--gripper-tcp", metavar="LINK", help="with --gripper FILE.urdf: the link at the grasp centre")


def apply_gripper_args(args, config) -> None:
    """Applies --gripper to `config` (a preset, or the box model of a gripper URDF)."""
    if not getattr(args, "gripper", None):
        return
    from . import grippers

    if args.gripper.lower().endswith(".urdf"):
        if not args.gripper_links:
            raise CliError("--gripper FILE.urdf needs --gripper-links PALM FINGER_A FINGER_B")
        p = grippers.from_urdf(
            args.gripper,
            palm_link=args.gripper_links[0],
            finger_links=tuple(args.gripper_links[1:]),
            tcp_link=args.gripper_tcp,
        )
    else:
        p = grippers.preset(args.gripper)
    p.apply(config)


def add_mesh_args(s, what: str) -> None:
    """--mesh, --mesh-points, --mesh-scale, --seed: `what` given as a mesh sampled by area (teach, plan)."""
    s.add_argument("--mesh", help=f"{what} as a triangle mesh (.obj/.ply), sampled by area with outward normals")
    s.add_argument("--mesh-points", type=int, default=2000, help="points sampled from --mesh (default 2000)")
    s.add_argument(
        "--mesh-scale",
        type=_positive,
        default=None,
        metavar="M",
        help="metres per mesh unit (default 0.001 for *_mm files, else 1)",
    )
    s.add_argument("--seed", type=int, default=0, help="seed of the mesh sampling (default 0)")


def _cloud_with_normals(path: str):
    """(points, normals or None) of a cloud file: the file's normals are used when it has them
    (finite unit vectors, one per point); otherwise the library estimates them."""
    from . import io

    data = io.read_cloud_data(path)
    points = np.ascontiguousarray(data.points)
    normals = np.asarray(data.normals)
    if len(normals) == len(points) and len(points):
        ok = np.isfinite(normals).all(axis=1) & (np.abs(np.linalg.norm(normals, axis=1) - 1.0) < 1e-3)
        if ok.all():
            return points, np.ascontiguousarray(normals)
        if ok.any():
            print(
                f"graspxfer: {path}: {int((~ok).sum())} of {len(ok)} stored normals are not unit vectors; "
                "estimating all normals instead",
                file=sys.stderr,
            )
    return points, None


def _mesh_input(path: str, points: int, seed: int, scale: Optional[float]):
    """(points, outward normals) sampled by area from a mesh file."""
    from . import io

    return io.mesh_cloud(path, points, seed, scale)


def _object_input(args):
    """(points, normals or None, source) of teach/plan --object: --cloud/--scene file or --mesh."""
    mesh = getattr(args, "mesh", None)
    if mesh:
        pts, nrm = _mesh_input(mesh, args.mesh_points, args.seed, args.mesh_scale)
        return pts, nrm, mesh
    path = getattr(args, "cloud", None) or getattr(args, "scene", None)
    if Path(path).suffix.lower() == ".obj":
        raise CliError(f"{path}: a mesh: pass it as --mesh (sampled by area with outward normals)")
    pts, nrm = _cloud_with_normals(path)
    return pts, nrm, path


BUILTIN = "builtin"


def _database(spec: str):
    """A TemplateDatabase from a folder, or the demo templates for 'builtin'."""
    from . import TemplateDatabase

    if spec == BUILTIN:
        from . import demo, sim

        return demo.demo_database([sim.make_template(c) for c in sim.CATEGORIES])
    return TemplateDatabase.load(spec)


def _write_json(path: str, data) -> None:
    _write_out(path, json.dumps(data, indent=1) + "\n", "the results")


def _write_out(path, text: str, what: str) -> None:
    """An output file written whole or not at all (a full disk leaves the old file as it was)."""
    from ._files import write_atomically

    try:
        write_atomically(path, text)
    except OSError as e:
        raise CliError(f"cannot write {what}: {e}") from None


def _executor_args(s) -> None:
    from .batch import EXECUTORS

    s.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="serial",
        help="where the work runs: serial (this process), process (local processes) or ray (a local Ray "
        "instance, or the cluster at --ray-address; needs pip install 'graspxfer[cluster]')",
    )
    s.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        help="parallel workers (default: 1 for serial, else this machine's CPUs)",
    )
    s.add_argument(
        "--ray-address",
        default=None,
        metavar="HOST:PORT",
        help="the Ray cluster to run on (started with `ray start --head`; 'auto' on a cluster machine); "
        "default: a local Ray instance with --workers CPUs",
    )
    s.add_argument(
        "--threads",
        type=_non_negative_int,
        default=None,
        help="planner threads per worker (PlannerConfig.num_threads; default: the config's for serial, "
        "else 1; 0 = all cores)",
    )
    s.add_argument(
        "--json",
        default=None,
        metavar="PATH",
        help="also write every object's outcome (no timings) as JSON: the same for every executor",
    )
