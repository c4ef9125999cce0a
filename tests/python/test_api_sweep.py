"""Every public function of the binding modules (and the cell-facing Python ones), called with hostile
arguments.

A sweep like this found that a scene point beyond float range aborted the process inside PCL's
kd-tree (perception.segment, perception.lccp) and that a list of grasps holding an array raised
pybind11's RuntimeError. Each module runs in a child process with a watchdog, so an abort or a
hang fails the test instead of killing pytest; inside, every call must either succeed or raise
what the library raises for bad input (graspxfer.Error, ValueError, TypeError, OSError,
KeyError, IndexError).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

MODULES = [
    "graspxfer",
    "graspxfer.io",
    "graspxfer.cpd",
    "graspxfer.perception",
    "graspxfer.recognition",
    "graspxfer.quality",
    "graspxfer.collision",
    "graspxfer.completion",
    "graspxfer.transfer",
    "graspxfer.orientation_search",
    "graspxfer.kinematics",
    "graspxfer.templates",
    "graspxfer.planner",
    "graspxfer.arm",
    "graspxfer.grippers",
    "graspxfer.cell",
    "graspxfer.bags",
]

CHILD = r"""
import importlib, inspect, sys, warnings
import numpy as np
warnings.simplefilter("ignore")
import graspxfer as gx

mod = importlib.import_module(sys.argv[1])
rng = np.random.default_rng(0)
cloud = rng.normal(size=(200, 3)) * 0.03
values = [None, np.full((5, 3), np.nan), np.full((50, 3), 1e300), np.zeros((0, 3)), np.zeros((7, 2)), cloud,
          2 * np.eye(4), np.full((4, 4), np.nan), -1, 0, 10**12, float("nan"), "", "/nonexistent/x", "/dev/zero",
          b"\xff", [[1, 2], [3]], [cloud], cloud.astype(np.float32)]
n = len(values)
calls = [()] + [(v,) for v in values] + [(values[i % n], values[(7 * i + 3) % n]) for i in range(2 * n)]
calls += [(cloud, cloud), (cloud, values[2]), (values[2], cloud), (cloud, cloud, cloud), (cloud, cloud, [cloud])]
allowed = (gx.Error, ValueError, TypeError, OSError, KeyError, IndexError)
swept = wrong = 0
for name in getattr(mod, "__all__", []):
    f = getattr(mod, name, None)
    if not callable(f) or (inspect.isclass(f) and issubclass(f, BaseException)):
        continue
    swept += 1
    for args in calls:
        try:
            f(*args)
        except allowed:
            pass
        except Exception as e:
            wrong += 1
            print(f"WRONG {name}{tuple(type(a).__name__ for a in args)}: {type(e).__name__}: {str(e)[:200]}")
print(f"SWEPT {swept} {wrong}")
"""


@pytest.mark.parametrize("module", MODULES)
def test_every_public_function_refuses_hostile_arguments_with_the_library_errors(module):
    p = subprocess.run(
        [sys.executable, "-c", CHILD, module], capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL
    )
    out = p.stdout + p.stderr
    assert p.returncode == 0, f"the child died (rc {p.returncode}):\n{out[-3000:]}"
    last = [line for line in out.splitlines() if line.startswith("SWEPT")]
    assert last, out[-3000:]
    swept, wrong = map(int, last[-1].split()[1:])
    assert wrong == 0, out[-3000:]
    assert swept >= 1
