"""The bundled problems compiled once per session: scene and MuJoCo model."""

from __future__ import annotations

import functools
from pathlib import Path

import pytest

from manipulation.scene import Scene, build_scene
from manipulation.simulation import MujocoScene, build_mujoco_model
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
BUNDLED = sorted(p.stem for p in PROBLEMS.glob("*.yaml"))


@functools.cache
def compiled(name: str) -> tuple[Scene, MujocoScene]:
    scene = build_scene(load_problem(PROBLEMS / f"{name}.yaml"))
    return scene, build_mujoco_model(scene)


@pytest.fixture(params=BUNDLED)
def bundled(request) -> tuple[Scene, MujocoScene]:
    return compiled(request.param)
