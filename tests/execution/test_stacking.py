"""Stacks executed in MuJoCo: a stacked cube rests on the one below by the real contact of
their boxes (no support solid under an object's polygon), and the tower stands at the end;
taken down, each cube lands where the plan puts it."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.execution import ExecutionOptions, classify, execute
from tests.execution.conftest import graph_of, plan_of, scene_of

POSITION, ANGLE = 0.005, np.deg2rad(3.0)


def test_the_put_on_a_cube_relates_the_cube_below():
    scene, plan = scene_of("ur3_tower"), plan_of("ur3_tower", 0)
    puts = [r for r in classify(graph_of("ur3_tower"), scene, plan) if r.kind == "put"]
    assert [scene.surfaces[r.support].owner for r in puts] == ["table", "cube_a", "cube_b"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur3_tower", "ur3_tower_unstack"])
def test_the_cubes_end_where_the_goal_stacks_them(name: str) -> None:
    scene, plan = scene_of(name), plan_of(name, 0)
    report, _ = execute(scene, plan, classify(graph_of(name), scene, plan), ExecutionOptions(vision=False))
    assert report.failure is None, report.failure
    for obj, result in report.objects.items():  # each cube within 5 mm and 3 degrees of its goal
        assert not result.dropped and result.position_error < POSITION and result.angle_error < ANGLE, (obj, result)
    assert report.success


@pytest.mark.slow
def test_the_construction_set_ends_assembled() -> None:
    # the magnets weld their spheres when their grasps close (not before: a weld needs the
    # sphere at the magnet); the objects otherwise stand on their feet (docs/execution.md)
    scene, plan = scene_of("construction_set"), plan_of("construction_set", 0)
    report, _ = execute(scene, plan, classify(graph_of("construction_set"), scene, plan), ExecutionOptions(vision=False))
    assert report.failure is None, report.failure
    for obj, result in report.objects.items():  # each within 2 mm and 1 degree of its goal
        assert not result.dropped and result.position_error < 0.002 and result.angle_error < np.deg2rad(1.0), (obj, result)
    assert report.success
