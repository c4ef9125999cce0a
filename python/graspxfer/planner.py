"""The whole pipeline in one object: ``Planner(database, robot, config).plan(cloud)``.

The stages run in C++ (graspxfer._core); this module only re-exports them and adds conveniences.
"""

from __future__ import annotations

import json
from typing import Any

from ._core import planner as _core_planner
from ._core.planner import *  # noqa: F403
from ._core.planner import GraspPlan, PlannerConfig, ScenePlan  # used below

__all__ = _core_planner.__all__ + ["config_from_dict", "config_to_dict", "config_yaml", "field_doc"]


def config_to_dict(config: PlannerConfig) -> dict[str, Any]:
    """Every field of a PlannerConfig as plain Python data (the JSON file format)."""
    if not isinstance(config, PlannerConfig):
        raise TypeError(f"config: expected a PlannerConfig, got {type(config).__name__}")
    return json.loads(config.to_json())


def config_from_dict(data: dict[str, Any]) -> PlannerConfig:
    """A PlannerConfig from plain data; missing fields keep their defaults, unknown ones raise."""
    return PlannerConfig.from_json(json.dumps(data), "<dict>")


# A few file keys differ from the C++ field names (a C++ keyword, a clearer file name).
_KEY_ALIASES = {"lambda": ("lam", "lambda_", "lambda")}


def field_doc(struct: str, key: str) -> str:
    """The header comment of field `key` of C++ struct `struct` ("" when it has none)."""
    from ._option_docs import DOCS

    fields = DOCS.get(struct, {})
    for name in _KEY_ALIASES.get(key, (key,)):
        if name in fields:
            return fields[name]
    return ""


def config_yaml(config: PlannerConfig | None = None, header: str = "") -> str:
    """Every field of a config as YAML, each with its documentation (the C++ header comment) as
    a comment above it; PlannerConfig.load reads it back unchanged. examples/cell.yaml is one."""
    import textwrap

    from ._option_docs import NESTED

    if not isinstance(header, str):
        raise TypeError(f"header: expected a str, got {type(header).__name__}")
    tree = config_to_dict(config if config is not None else PlannerConfig())
    out: list[str] = [f"# {line}" if line else "#" for line in header.splitlines()]
    if out:
        out.append("")

    def emit(struct: str, d: dict, indent: int) -> None:
        pad = " " * indent
        for key in sorted(d):
            doc = field_doc(struct, key)
            if doc:
                out.extend(pad + "# " + line for line in textwrap.wrap(doc, max(40, 100 - indent)))
            value = d[key]
            child = NESTED.get(struct, {}).get(key)
            if isinstance(value, dict):
                out.append(f"{pad}{key}:")
                emit(child or "", value, indent + 2)
            else:
                out.append(f"{pad}{key}: {json.dumps(value)}")

    emit("PlannerConfig", tree, 0)
    return "\n".join(out) + "\n"


def _to_moveit(self, config=None, **options):
    """This plan as MoveIt takes it: ``moveit_msgs/Grasp`` and ``vision_msgs/Detection3D`` fields
    as plain data (graspxfer.cell.to_moveit, which documents the mapping and the options)."""
    from .cell import to_moveit

    return to_moveit(self, config, **options)


GraspPlan.to_moveit = _to_moveit
ScenePlan.to_moveit = _to_moveit
