"""Both planners on every bundled problem, each plan checked densely by ``conftest``'s
checker (scene geometry only) and by ``manip check-plan``'s."""

import pinocchio as pin
import pytest

from manipulation.planning.validation.check import PlanChecker
from manipulation.errors import PlanningFailed
from manipulation.planning.planner import plan

from tests.bundled import planned

from ..conftest import dense_problems, scene_of

FAST = [("ur3_box_table", "sequence"), ("ur3_box_table", "rrt"), ("panda_box", "sequence"), ("ur3_spheres", "sequence"),
        ("dual_arm_carry", "sequence"), ("dual_arm_carry", "rrt"), ("ur3_tower", "sequence"),
        ("ur3_tower_unstack", "sequence")]
SLOW = [("panda_box", "rrt"), ("dual_arm_handover", "sequence"), ("ur3_spheres", "rrt"), ("ur3_tower", "rrt"),
        ("ur3_tower_unstack", "rrt")]


def _check(problem: str, planner: str, timeout: float):
    scene = scene_of(problem)
    result = planned(problem, planner, 0, timeout)
    assert dense_problems(scene, result) == []
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []
    for s in result.segments:
        assert len(s.times) == len(s.waypoints) and s.times[0] == 0.0
    return result


@pytest.mark.parametrize("problem,planner", FAST)
def test_plan_is_valid(problem: str, planner: str) -> None:
    _check(problem, planner, timeout=60)


@pytest.mark.slow
@pytest.mark.parametrize("problem,planner", SLOW)
def test_plan_is_valid_slow(problem: str, planner: str) -> None:
    _check(problem, planner, timeout=120)


@pytest.mark.parametrize("planner", ["sequence", "rrt"])
def test_plan_without_shortcuts_is_valid(planner: str) -> None:
    # planner.shortcuts off (HPP's footing: its solve() does not optimize): the closed
    # chain's and the leaves' paths as the searches found them, each still checked
    scene = scene_of("dual_arm_carry")
    result = plan(scene.with_planner_settings(shortcuts=False), planner, seed=0, timeout=60)
    assert dense_problems(scene, result) == []
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []
    shortened = planned("dual_arm_carry", planner, 0, 60)  # test_plan_is_valid's
    assert _length(scene, result) > _length(scene, shortened)


def _length(scene, result) -> float:
    return sum(pin.distance(scene.model, a, b) for s in result.segments for a, b in zip(s.waypoints[:-1], s.waypoints[1:]))


def test_tower_is_unstacked_from_the_top() -> None:
    # the gripper approaches a cube from above, where the cube on it sits: only the top one can be taken
    result = planned("ur3_tower_unstack", "sequence", 0, 60)
    picked = [s.transition.split(" > ")[1].split("/")[0] for s in result.segments if s.transition.endswith("| f_01")]
    assert picked == ["cube_c", "cube_b", "cube_a"]


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["sequence", "rrt"])
def test_construction_set_is_assembled(planner: str) -> None:
    # hpp_benchmark's construction-set, its 2 cm security margin included; the rrt's trees
    # meet only where a magnet took the other tree's rotation of its sphere, or across a
    # magnet's grasp (the leaves of the states past it differ by that rotation)
    scene = scene_of("construction_set")
    # the rrt's outcome within a budget depends on the machine's load (its matching
    # transits are planned for a time): the first of seeds 0-2 that plans, in the order of
    # their cost (seed 1 plans in 3 s of CPU, 2 in 33 s, 0 in 100 s)
    seeds = (1, 2, 0) if planner == "rrt" else (0,)
    for seed in seeds:
        try:
            result = planned("construction_set", planner, seed, 150)
            break
        except PlanningFailed:
            if seed == seeds[-1]:
                raise
    assert dense_problems(scene, result) == []
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []
    assert result.segments[-1].to_state == "cylinder0/magnet0 grasps sphere0/magnet : cylinder0/magnet1 grasps sphere1/magnet"
