"""Both planners on every bundled problem, each plan checked densely by ``conftest``'s
checker (scene geometry only) and by ``manip check-plan``'s."""

import pytest

from manipulation.planning.validation.check import PlanChecker
from manipulation.planning.planner import plan

from ..conftest import dense_problems, scene_of

FAST = [("ur3_box_table", "sequence"), ("ur3_box_table", "rrt"), ("panda_box", "sequence"), ("ur3_spheres", "sequence"),
        ("dual_arm_carry", "sequence"), ("dual_arm_carry", "rrt")]
SLOW = [("panda_box", "rrt"), ("dual_arm_handover", "sequence"), ("ur3_spheres", "rrt")]


def _check(problem: str, planner: str, timeout: float) -> None:
    scene = scene_of(problem)
    result = plan(scene, planner, seed=0, timeout=timeout)
    assert dense_problems(scene, result) == []
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []
    for s in result.segments:
        assert len(s.times) == len(s.waypoints) and s.times[0] == 0.0


@pytest.mark.parametrize("problem,planner", FAST)
def test_plan_is_valid(problem: str, planner: str) -> None:
    _check(problem, planner, timeout=60)


@pytest.mark.slow
@pytest.mark.parametrize("problem,planner", SLOW)
def test_plan_is_valid_slow(problem: str, planner: str) -> None:
    _check(problem, planner, timeout=120)
