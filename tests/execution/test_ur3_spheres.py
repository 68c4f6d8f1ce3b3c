"""ur3_spheres executed in MuJoCo: HPP's ground keeps its solid 1 cm below the polygon the
spheres rest on, and two spheres lie on it at once (the lift and the put relate the
grasped one's surface, not the other's)."""

from __future__ import annotations

import pytest

from manipulation.execution import ExecutionOptions, classify, execute
from tests.execution.conftest import graph_of, plan_of, scene_of
from tests.execution.test_executor import CONTINUOUS, assert_reached_goal

NAME, SEED = "ur3_spheres", 1
SURFACE_KINDS = ("lift", "put")


def test_the_surface_tasks_relate_the_grasped_sphere():
    scene, plan = scene_of(NAME), plan_of(NAME, SEED)
    roles = classify(graph_of(NAME), scene, plan)
    placing = [r for r in roles if r.kind in SURFACE_KINDS or r.surface is not None]
    assert {r.kind for r in placing} >= set(SURFACE_KINDS)
    for role in placing:
        assert scene.surfaces[role.surface].owner == role.obj, role
        assert not scene.surfaces[role.support].on_object, role


@pytest.mark.slow
def test_ur3_spheres_swaps_the_spheres_on_the_ground() -> None:
    scene, plan = scene_of(NAME), plan_of(NAME, SEED)
    report, _ = execute(scene, plan, classify(graph_of(NAME), scene, plan), ExecutionOptions(vision=False))
    assert_reached_goal(report)  # the welds found each sphere where the plan has it
    assert report.max_limit_violation == 0.0
    assert report.boundary_command_jump < CONTINUOUS
    grasps = [s for s in report.segments if s.kind == "grasp"]
    assert len(grasps) >= 2 and all(s.end is not None for s in report.segments)
    # on the support at the polygon, not 1 cm lower on HPP's collision box
    assert all(r.position_error < 1e-3 for r in report.objects.values()), report.objects
