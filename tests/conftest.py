"""Fixtures every test package shares: bundled problems edited into variants, and the
plan ``manip plan`` writes for panda_box."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from manipulation.cli import main

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


@pytest.fixture
def problem_variant(tmp_path: Path) -> Callable[..., Path]:
    """``problem_variant(name, (old, new), ...)``: the path of bundled problem ``name``
    with each ``old`` text (which must occur in it) replaced by ``new``, in ``tmp_path``."""

    def make(name: str, *edits: tuple[str, str]) -> Path:
        text = (PROBLEMS / f"{name}.yaml").read_text()
        for old, new in edits:
            assert old in text
            text = text.replace(old, new)
        path = tmp_path / f"{name}_variant.yaml"
        path.write_text(text)
        return path

    return make


@pytest.fixture(scope="session")
def panda_box_plan(tmp_path_factory) -> Path:
    """The plan file of ``manip plan problems/panda_box.yaml`` (read it, do not edit it)."""
    out = tmp_path_factory.mktemp("panda_box_plan") / "plan.json"
    assert main(["plan", str(PROBLEMS / "panda_box.yaml"), "-o", str(out), "--quiet"]) == 0
    return out
