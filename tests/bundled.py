"""Scenes and plans of the bundled problems, made once per test session and shared by
every test package (the planning tests check a plan that the execution tests then run).

A plan depends only on its problem, planner and seed: the timeout is the limit at which a
search gives up, so the plan made under the first caller's timeout is every caller's. Read
what these return; do not edit it (``Scene.with_planner_settings`` makes a variant)."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from manipulation.planning.plan_file import Plan
from manipulation.planning.planner import plan
from manipulation.scene import Scene, build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


@cache
def scene_of(name: str) -> Scene:
    """The scene of bundled problem ``name``."""
    return build_scene(load_problem(PROBLEMS / f"{name}.yaml"))


_PLANS: dict[tuple[str, str, int], Plan] = {}  # the timeout stays out of the key


def planned(name: str, planner: str, seed: int, timeout: float) -> Plan:
    """``planner``'s plan of bundled problem ``name`` with ``seed`` (raises
    ``PlanningFailed`` when none within ``timeout``; a failure is not kept)."""
    key = (name, planner, seed)
    if key not in _PLANS:
        _PLANS[key] = plan(scene_of(name), planner, seed, timeout)
    return _PLANS[key]
