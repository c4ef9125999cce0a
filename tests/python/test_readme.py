"""Every ```python block of README.md and docs/guide.md runs as written (issue 15), each in a fresh
interpreter, in a scratch folder that holds the repository's examples/ (the README loads
examples/cell.yaml)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
GUIDE = ROOT / "docs" / "guide.md"


def python_blocks() -> list[tuple[str, str]]:
    out = []
    for path in (README, GUIDE):
        text = path.read_text()
        for m in re.finditer(r"^```python\n(.*?)^```", text, re.MULTILINE | re.DOTALL):
            out.append((f"{path.relative_to(ROOT)}:{text[: m.start()].count(chr(10)) + 1}", m.group(1)))
    return out


BLOCKS = python_blocks()


def test_the_readme_and_the_guide_have_python_blocks():
    assert sum(w.startswith("README") for w, _ in BLOCKS) >= 1 and len(BLOCKS) >= 4


def test_the_readme_stays_a_short_user_guide():
    # install, the two commands, the quick starts, the CLI, links; the rest lives in docs/guide.md
    assert len(README.read_text().splitlines()) < 250


@pytest.mark.parametrize("line, code", BLOCKS, ids=[w for w, _ in BLOCKS])
def test_readme_block_runs(line, code, tmp_path):
    if re.search(r"^from graspxfer import .*\bsim\b", code, re.MULTILINE):
        pytest.importorskip("mujoco", reason="the physics block needs graspxfer[sim]")
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    env = dict(os.environ, MPLBACKEND="Agg", OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "2"))
    # -W: the documentation uses no deprecated graspxfer name (their warnings start "graspxfer.").
    cmd = [sys.executable, "-W", "error:graspxfer.:DeprecationWarning", "-c", code]
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, f"{line} failed:\n{r.stderr[-3000:]}"
