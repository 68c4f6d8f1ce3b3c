"""A plan of ur3_box_table (sequence planner, seed 1: under a second), planned once."""

from __future__ import annotations

from pathlib import Path

import pytest

from manipulation.cli import main

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
UR3_BOX = PROBLEMS / "ur3_box_table.yaml"


@pytest.fixture(scope="session")
def ur3_plan(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("ur3_plan") / "plan.json"
    assert main(["plan", str(UR3_BOX), "-o", str(out), "--planner", "sequence", "--seed", "1", "--quiet"]) == 0
    return out
