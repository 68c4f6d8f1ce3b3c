"""Scenes and plans of the bundled problems, planned once per session."""

from __future__ import annotations

from functools import cache

from manipulation.graph import compile_graph
from tests.bundled import PROBLEMS, planned, scene_of  # noqa: F401  (the execution tests import them from here)


# seeds whose plans the bundled problems' tests use
SEEDS = {"ur3_box_table": 1, "panda_box": 1, "dual_arm_handover": 1}


def plan_of(name: str, seed: int | None = None):
    return planned(name, "sequence", SEEDS[name] if seed is None else seed, scene_of(name).problem.planner.timeout)


@cache
def graph_of(name: str):
    return compile_graph(scene_of(name))


def drilled_with_and_without_vision(name: str, moved, holes: int):
    """Reports of the seed-0 plan of a drilling problem executed with the part moved by
    ``moved``, vision on then off, after the checks every such problem must pass: with
    vision, the part localized, re-planned and all ``holes`` hit; open loop, none."""
    from manipulation.execution import ExecutionOptions, classify, execute

    scene = scene_of(name)
    plan = planned(name, "sequence", 0, 60)
    roles = classify(graph_of(name), scene, plan)
    seen, _ = execute(scene, plan, roles, ExecutionOptions(vision=True, perturbations=(moved,)))
    assert seen.success, seen.failure
    assert len(seen.holes) == holes and all(h.within_tolerance for h in seen.holes.values())
    assert seen.localization[0]["moved_from_model_m"] > 0.03 and seen.replan_s is not None
    blind, _ = execute(scene, plan, roles, ExecutionOptions(vision=False, perturbations=(moved,)))
    assert not blind.success and sum(h.within_tolerance for h in blind.holes.values()) == 0
    return seen, blind
