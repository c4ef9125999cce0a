"""Every ```python block of README.md runs as written (issue 15), each in a fresh interpreter, in a
scratch folder that holds the repository's examples/ (the README loads examples/cell.yaml)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"


def python_blocks() -> list[tuple[int, str]]:
    text = README.read_text()
    out = []
    for m in re.finditer(r"^```python\n(.*?)^```", text, re.MULTILINE | re.DOTALL):
        out.append((text[:m.start()].count("\n") + 1, m.group(1)))
    return out


BLOCKS = python_blocks()


def test_the_readme_has_python_blocks():
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize("line, code", BLOCKS, ids=[f"README.md:{line}" for line, _ in BLOCKS])
def test_readme_block_runs(line, code, tmp_path):
    if re.search(r"^from graspxfer import .*\bsim\b", code, re.MULTILINE):
        pytest.importorskip("mujoco", reason="the physics block needs graspxfer[sim]")
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    env = dict(os.environ, MPLBACKEND="Agg", OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "2"))
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600,
                       env=env)
    assert r.returncode == 0, f"README.md:{line} failed:\n{r.stderr[-3000:]}"
