"""Scenes of the bundled problems, built once per test session."""

from __future__ import annotations

import importlib.metadata as md
from pathlib import Path

import pytest

from manipulation.scene import Scene, build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
SHARE = Path(md.distribution("example-robot-data").locate_file("cmeel.prefix/share")).resolve()
BUNDLED = ("ur3_box_table", "ur3_spheres", "panda_box", "dual_arm_handover")

_cache: dict[str, Scene] = {}


def bundled_scene(name: str) -> Scene:
    """The scene of ``problems/<name>.yaml``; built once, shared (never modify it)."""
    if name not in _cache:
        _cache[name] = build_scene(load_problem(PROBLEMS / f"{name}.yaml"))
    return _cache[name]


@pytest.fixture(params=BUNDLED)
def any_scene(request) -> Scene:
    return bundled_scene(request.param)


@pytest.fixture
def ur3() -> Scene:
    return bundled_scene("ur3_box_table")


@pytest.fixture
def spheres() -> Scene:
    return bundled_scene("ur3_spheres")


@pytest.fixture
def panda() -> Scene:
    return bundled_scene("panda_box")


@pytest.fixture
def dual() -> Scene:
    return bundled_scene("dual_arm_handover")
