"""Helpers shared by the hardening tests (test_hardening_*.py, issue 14): run a call in a fresh
interpreter, so that a crash or a hang fails one test instead of killing pytest, a small
box-shaped cloud, and a config tree that sets one dotted key.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest


def in_child(code: str, timeout: float = 20.0) -> str:
    """Runs `code` in a fresh interpreter; returns its stdout. Fails on a crash or a hang."""
    try:
        r = subprocess.run(
            [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"hung for more than {timeout} s")
    assert r.returncode == 0, f"child died with {r.returncode}: {r.stderr[-2000:]}"
    return r.stdout


def expect_child_raises(setup: str, call: str, exc: str = "graspxfer.ConfigError", timeout: float = 20.0) -> str:
    out = in_child(
        f"""
import graspxfer, numpy as np, sys
from graspxfer import io
{setup}
try:
    {call}
except {exc} as e:
    print("RAISED", type(e).__name__, str(e)[:300])
else:
    print("NO ERROR")
""",
        timeout,
    )
    assert "RAISED" in out, out
    return out


def box(n=60, seed=0):
    rng = np.random.default_rng(seed)
    p = rng.uniform(-1, 1, (n, 3))
    k = rng.integers(0, 3, n)
    p[np.arange(n), k] = np.sign(p[np.arange(n), k])
    return p * [0.04, 0.03, 0.05]


def config_tree(key: str, value) -> dict:
    """The nested config dict that sets one dotted key: config_tree("ik.seed", v) == {"ik": {"seed": v}}."""
    tree: dict = {}
    node = tree
    parts = key.split(".")
    for k in parts[:-1]:
        node = node.setdefault(k, {})
    node[parts[-1]] = value
    return tree
