"""Scenes and plans of the bundled problems, planned once per session."""

from __future__ import annotations

from functools import cache
from pathlib import Path

from manipulation.graph import compile_graph
from manipulation.planning.planner import plan as run_planner
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


@cache
def scene_of(name: str):
    return build_scene(load_problem(PROBLEMS / f"{name}.yaml"))


# seeds whose plans the bundled problems' tests use
SEEDS = {"ur3_box_table": 1, "panda_box": 1, "dual_arm_handover": 1}


@cache
def plan_of(name: str, seed: int | None = None):
    scene = scene_of(name)
    seed = SEEDS[name] if seed is None else seed
    return run_planner(scene, "sequence", seed, scene.problem.planner.timeout)


@cache
def graph_of(name: str):
    return compile_graph(scene_of(name))
