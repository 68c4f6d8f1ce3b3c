"""A robot with a floating root is not simulated yet: building its MuJoCo model is
refused with a located message (exit code 2), never a wrong model."""

from __future__ import annotations

from pathlib import Path

import pytest

from manipulation.scene import build_scene
from manipulation.simulation import build_mujoco_model
from manipulation.simulation.mjcf import FloatingRootNotSimulated
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


def test_floating_root_is_refused_with_its_location() -> None:
    path = PROBLEMS / "pr2_boxes.yaml"
    scene = build_scene(load_problem(path))
    with pytest.raises(FloatingRootNotSimulated) as e:
        build_mujoco_model(scene)
    line = next(i + 1 for i, text in enumerate(path.read_text().splitlines()) if "root_joint: planar" in text)
    assert f"{path}:{line}:" in str(e.value) and "not supported yet" in str(e.value)
    assert e.value.exit_code == 2
