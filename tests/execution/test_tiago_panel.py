"""Drilling tiago_panel in MuJoCo: the base drives between the two groups of holes, the
fixed camera localizes the panel, and every hole is hit within 1 mm / 1 deg with vision
on; open loop, the moved panel's holes are missed."""

from __future__ import annotations

import numpy as np
import pytest

from manipulation.execution import ExecutionOptions, Perturbation, classify, execute

from .conftest import graph_of, scene_of

PANEL = "tiago_panel"
MOVED = Perturbation("panel", 0.03, -0.02, np.radians(6.0))


@pytest.mark.slow
def test_every_hole_within_1mm_with_vision_and_missed_open_loop() -> None:
    from manipulation.planning.planner import plan as run_planner

    scene = scene_of(PANEL)
    plan = run_planner(scene, "sequence", 0, 60)
    roles = classify(graph_of(PANEL), scene, plan)
    seen, _ = execute(scene, plan, roles, ExecutionOptions(vision=True, perturbations=(MOVED,)))
    assert seen.success, seen.failure
    assert len(seen.holes) == 6 and all(h.within_tolerance for h in seen.holes.values())
    assert seen.localization[0]["moved_from_model_m"] > 0.03 and seen.replan_s is not None
    for seg in seen.segments:  # the base follows its plan while it drives between the groups
        assert seg.roots["tiago"]["base_position_error"] < 0.005, seg.transition
    blind, _ = execute(scene, plan, roles, ExecutionOptions(vision=False, perturbations=(MOVED,)))
    assert not blind.success and sum(h.within_tolerance for h in blind.holes.values()) == 0
