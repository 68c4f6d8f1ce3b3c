"""The visit planner on ur10_plate: the plan is valid (``check-plan``'s checker), the
part never moves, every hole is visited once with the tool on its axis all along the
insertion and on the hole frame at the bottom; the orders; unreachable holes named."""

from __future__ import annotations

from functools import cache

import numpy as np
import pinocchio as pin
import pytest

from manipulation.errors import PlanningFailed
from manipulation.graph import compile_graph
from manipulation.planning.planner import plan
from manipulation.planning.planners.visits import is_dwell
from manipulation.planning.tour import tour_cost
from manipulation.planning.validation.check import PlanChecker
from manipulation.scene import build_scene
from manipulation.spec import load_problem

from tests.bundled import planned

from ..conftest import moves_of, scene_of

HOLES = [f"plate/hole_{i}" for i in range(1, 9)]
GIVEN = ("order: shortest", "order: given")


@cache
def plate_plan():
    scene = scene_of("ur10_plate")
    return scene, planned("ur10_plate", "sequence", 0, 60)


def _tool_and_hole(scene, q: np.ndarray, hole: str) -> tuple[pin.SE3, pin.SE3]:
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    return data.oMf[scene.grippers["ur10/drill"].frame_id], data.oMf[scene.handles[hole].frame_id]


def _visited(scene, result) -> list[str]:
    graph = compile_graph(scene)
    return [graph.state(s.from_state).grasps[0][1] for s in result.segments if is_dwell(graph, s)]


def test_plan_is_valid_and_returns_home() -> None:
    scene, result = plate_plan()
    assert result.planner == "visit"
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []
    assert np.allclose(result.segments[0].waypoints[0], scene.q_init)
    assert np.allclose(result.segments[-1].waypoints[-1], scene.q_init, atol=1e-9)


def test_the_part_never_moves() -> None:
    scene, result = plate_plan()
    assert {t: d for t, d in moves_of(scene, result, "plate").items() if d >= 1e-9} == {}


def test_every_hole_once_tool_on_the_hole_at_the_bottom_for_the_dwell() -> None:
    scene, result = plate_plan()
    assert sorted(_visited(scene, result)) == HOLES
    graph = compile_graph(scene)
    for s in result.segments:
        if not is_dwell(graph, s):
            continue
        assert s.times[-1] == pytest.approx(scene.problem.goal.dwell_s)
        hole = graph.state(s.from_state).grasps[0][1]
        tool, frame = _tool_and_hole(scene, s.waypoints[0], hole)
        assert np.linalg.norm(tool.translation - frame.translation) < 1e-4
        assert np.arccos(np.clip(tool.rotation[:, 0] @ frame.rotation[:, 0], -1, 1)) < 1e-3


def test_insertion_and_retraction_stay_on_the_axis() -> None:
    scene, result = plate_plan()
    inserts = [s for s in result.segments if s.transition.endswith("_12") or s.transition.endswith("_21")]
    assert len(inserts) == 2 * len(HOLES)
    for s in inserts:
        hole = s.transition.split(" ")[2]
        for a, b in zip(s.waypoints[:-1], s.waypoints[1:]):
            for q in (a, pin.interpolate(scene.model, a, b, 0.5)):
                tool, frame = _tool_and_hole(scene, q, hole)
                local = frame.actInv(tool.translation)
                assert np.hypot(local[1], local[2]) < 2e-4, s.transition  # off the axis
                assert -0.0501 < local[0] < 1e-4  # between the stand-off and the bottom
                assert tool.rotation[:, 0] @ frame.rotation[:, 0] > np.cos(1e-3)


def test_given_order_is_the_yaml_order_and_shortest_is_no_longer(problem_variant) -> None:
    scene = build_scene(load_problem(problem_variant("ur10_plate", GIVEN)))
    given = plan(scene, "sequence", seed=0, timeout=60)
    assert _visited(scene, given) == HOLES
    from manipulation.planning.planners.visits import reach, transit_costs
    from manipulation.graph.tasks import visit_targets
    from manipulation.planning.problem import PlanningProblem

    pp = PlanningProblem.of(scene, 0, 60)
    standoffs = [reach(pp, t).standoff for t in visit_targets(scene)]
    cost = transit_costs(pp, standoffs)
    shortest_scene, shortest = plate_plan()
    order = [HOLES.index(h) for h in _visited(shortest_scene, shortest)]
    assert tour_cost(order, cost, True) <= tour_cost(list(range(8)), cost, True) + 1e-9


def test_unreachable_holes_are_named_with_their_reason_after_the_others(problem_variant) -> None:
    path = problem_variant(
        "ur10_plate",
        ("hole_4: {pose: {xyz: [0.0, 0.21, 0.1]}", "hole_4: {pose: {xyz: [0.0, 3.0, 0.1]}"),
        ("environment:\n", "environment:\n  clamp:\n    shape: {type: box, size: [0.1, 0.1, 0.1]}\n"
                          "    pose: {xyz: [0.74, -0.21, 0.5]}\n"))
    with pytest.raises(PlanningFailed) as e:
        plan(build_scene(load_problem(path)), "sequence", seed=0, timeout=60)
    msg = str(e.value)
    assert "2 of the 8 handles" in msg
    assert "'plate/hole_4' by 'ur10/drill': out of reach" in msg
    assert "'plate/hole_8' by 'ur10/drill': in collision at the stand-off" in msg and "clamp" in msg


class _Clock:
    def __init__(self, left: float) -> None:
        self.left = left

    def time_left(self) -> float:
        return self.left


def test_a_transit_gets_its_share_of_the_time_left_and_never_less_than_the_floor() -> None:
    from manipulation.planning.planners.visits import TRANSIT_BUDGET, transit_budget

    assert transit_budget(_Clock(60.0), 4) == 15.0
    assert transit_budget(_Clock(60.0), 1) == 60.0
    assert transit_budget(_Clock(5.0), 4) == TRANSIT_BUDGET
    assert transit_budget(_Clock(60.0), 0) == 60.0
