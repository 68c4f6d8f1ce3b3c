"""``docs/api.md``: its worked example runs, and the API it names exists."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import manipulation
from manipulation import api

ROOT = Path(__file__).resolve().parents[1]
PAGE = (ROOT / "docs" / "api.md").read_text()


def test_every_name_of_the_page_exists_and_every_public_one_is_on_it() -> None:
    named = set(re.findall(r"`manipulation\.(\w+)", PAGE))
    assert named and all(hasattr(manipulation, n) for n in named)
    methods = re.findall(r"`(Problem|Graph|Plan|PlanCheck|Report)\.(\w+)", PAGE)
    assert methods and all(hasattr(getattr(api, cls), name) or name in getattr(api, cls).__annotations__
                           for cls, name in methods)
    undocumented = [n for n in api.__all__ if n not in PAGE]
    assert not undocumented


@pytest.mark.slow
def test_the_worked_example_runs(tmp_path: Path) -> None:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    done = subprocess.run([sys.executable, "docs/examples/api_tour.py", str(tmp_path)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "init state 'free'" in out and "PlanningFailed (exit code 3)" in out
    assert "check: valid" in out and "execution: success" in out
    assert {p.name for p in tmp_path.iterdir()} == {"graph.dot", "plan.json", "report.json"}
