"""graspxfer config: print (or write) a planner config as YAML with every field documented.
Split from cli.py."""

from __future__ import annotations

import sys

from ._cli_common import _matrix, _write_out, add_config_args, add_subcommand


def add_parser(sub) -> None:
    """Adds ``graspxfer config`` to `sub`: the config to start from, the camera pose, where to write it."""
    c = add_subcommand(sub, "config", run, help="print a planner config as YAML with every field documented")
    add_config_args(
        c, "start from this config file (default: the defaults)", "set the camera pose (16 numbers or a file)"
    )
    c.add_argument("--out", help="write it here (default: stdout)")


def run(args) -> int:
    from . import PlannerConfig
    from .planner import config_yaml

    config = PlannerConfig.load(args.config) if args.config else PlannerConfig()
    T = _matrix(args.T_base_camera, "--T-base-camera")
    if T is not None:
        config.T_base_camera = T
    text = config_yaml(
        config,
        header="graspxfer planner config: every field, with its documentation.\n"
        "Load with graspxfer.PlannerConfig.load(path) or graspxfer plan --config path;\n"
        "every field is optional (missing ones keep their defaults).",
    )
    if args.out:
        _write_out(args.out, text, "the config")
        print(f"graspxfer config: wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0
