"""Grasp execution in physics: does the planned grasp hold the part?

An optional extra: ``pip install 'graspxfer[sim]'`` brings MuJoCo (the physics) and CoACD (convex
decomposition of concave meshes). Importing this subpackage does not import either; the first
simulation does, and raises ``MissingDependencyError`` (a ``graspxfer.Error`` and an
``ImportError``) with the install command when one is missing.

>>> from graspxfer import sim                                                        # doctest: +SKIP
>>> r = sim.simulate_grasp(mesh, T_world_object, T_world_grasp, width=0.05)          # doctest: +SKIP
>>> r.success, r.outcome, r.lift_height, r.slip                                      # doctest: +SKIP

Submodules: ``grasp`` (simulate_grasp, SimOptions, SimResult, Simulator), ``cell`` (the MJCF model of
table, object and gripper), ``decompose`` (convex decomposition with an on-disk cache), ``plans``
(frames between planner output and the simulated cell, batch helpers for the demo and the CLI),
``render`` (optional pictures of the phases).
"""
from __future__ import annotations

from .._core import Error


class MissingDependencyError(Error, ImportError):
    """An optional dependency of graspxfer.sim (mujoco, coacd) is not installed."""


from .decompose import Decomposition, DecompositionOptions, cache_dir, decompose, mesh_hash  # noqa: E402
from .grasp import OUTCOMES, SimOptions, SimResult, Simulator, simulate_grasp, simulate_grasps  # noqa: E402


def available() -> bool:
    """True when MuJoCo can be imported (the physics runs)."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


__all__ = [
    "OUTCOMES", "Decomposition", "DecompositionOptions", "MissingDependencyError", "SimOptions", "SimResult",
    "Simulator", "available", "cache_dir", "decompose", "mesh_hash", "simulate_grasp", "simulate_grasps",
]
