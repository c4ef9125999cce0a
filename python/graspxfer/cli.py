"""The ``graspxfer`` command: demo, teach, plan, eval, simulate, config.

Bad arguments and files exit with status 2 and one line on stderr, never a traceback.
Each subcommand lives in its own module (_cli_demo.py, _cli_teach.py, _cli_plan.py, _cli_eval.py,
_cli_config.py, _cli_sim.py) with ``add_parser(sub)`` for its arguments and ``run(args)``;
_cli_common.py holds what they share. This module assembles the parser and turns errors into exit
codes; the names below stay importable from here.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Optional

from . import _cli_config, _cli_demo, _cli_eval, _cli_plan, _cli_sim, _cli_teach

# graspxfer.cli's names before the split, re-exported (``name as name``: still importable from here).
from ._cli_common import _MAX_SMALL_FILE as _MAX_SMALL_FILE
from ._cli_common import BUILTIN as BUILTIN
from ._cli_common import CliError as CliError
from ._cli_common import _cloud_with_normals as _cloud_with_normals
from ._cli_common import _database as _database
from ._cli_common import _executor_args as _executor_args
from ._cli_common import _int_at_least as _int_at_least
from ._cli_common import _matrix as _matrix
from ._cli_common import _mesh_input as _mesh_input
from ._cli_common import _non_negative as _non_negative
from ._cli_common import _non_negative_int as _non_negative_int
from ._cli_common import _object_input as _object_input
from ._cli_common import _positive as _positive
from ._cli_common import _positive_int as _positive_int
from ._cli_common import _print_table as _print_table
from ._cli_common import _progress as _progress
from ._cli_common import _read_small_file as _read_small_file
from ._cli_common import _read_small_text as _read_small_text
from ._cli_common import _robot as _robot
from ._cli_common import _sets_key as _sets_key
from ._cli_common import _write_json as _write_json
from ._cli_common import _write_out as _write_out
from ._cli_config import run as cmd_config
from ._cli_demo import _print_physics_summary  # noqa: F401
from ._cli_demo import run as cmd_demo
from ._cli_eval import run as cmd_eval
from ._cli_plan import _bag_input, _plan_input, _planner, _roi, table_camera_pose  # noqa: F401
from ._cli_plan import run as cmd_plan
from ._cli_sim import _eval_physics, _load_plan_grasp, _sim_args, _sim_options  # noqa: F401
from ._cli_sim import run as cmd_simulate
from ._cli_teach import _load_grasps  # noqa: F401
from ._cli_teach import run as cmd_teach

__all__ = [
    "CliError",
    "build_parser",
    "cmd_config",
    "cmd_demo",
    "cmd_eval",
    "cmd_plan",
    "cmd_simulate",
    "cmd_teach",
    "main",
    "table_camera_pose",
]

#: The subcommands in the order ``graspxfer --help`` lists them.
_COMMANDS = (_cli_demo, _cli_teach, _cli_plan, _cli_eval, _cli_config, _cli_sim)


def build_parser() -> argparse.ArgumentParser:
    """The ``graspxfer`` argument parser: --version and one subparser per command module."""
    from . import __version__

    p = argparse.ArgumentParser(
        prog="graspxfer", description="Category-level grasp transfer with non-rigid registration."
    )
    p.add_argument("--version", action="version", version=f"graspxfer {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in _COMMANDS:
        module.add_parser(sub)
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from . import Error

    try:
        return int(args.func(args))
    except (CliError, Error, ValueError, OSError) as e:
        print(f"graspxfer {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("graspxfer: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
