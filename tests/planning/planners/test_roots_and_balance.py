"""Both planners with floating roots (pr2_boxes: a planar base) and standing robots
(talos_box, romeo_placard: free-flyer root, feet fixed, CoM over them): each plan checked by the
scene-only checker and by check-plan's, the base driving where it must, and the balance
read directly from pinocchio's frames and CoM (no constraint code) at every sample."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.graph import compile_graph
from manipulation.planning.planners.sequence import state_sequences
from manipulation.planning.problem import PlanningProblem
from manipulation.planning.validation.check import PlanChecker

from tests.bundled import planned

from ..conftest import dense_problems, scene_of

BALANCE_TOLERANCE = 1e-3  # m, rad: the projector's threshold is 1e-4 on each leaf


def _valid_plan(problem: str, planner: str, timeout: float):
    scene = scene_of(problem)
    result = planned(problem, planner, 0, timeout)
    assert dense_problems(scene, result) == []
    assert [str(f) for f in PlanChecker(scene).failures(result)] == []
    return scene, result


@pytest.mark.parametrize("planner", ["sequence", "rrt"])
def test_pr2_drives_its_base_to_the_other_table(planner: str) -> None:
    scene, result = _valid_plan("pr2_boxes", planner, timeout=60)
    root = scene.roots["pr2"]
    xy = np.array([w[root.idx_q:root.idx_q + 2] for s in result.segments for w in s.waypoints])
    assert np.ptp(xy[:, 1]) > 1.5  # the tables are 2 m apart: no arm reaches both
    unit = np.array([np.hypot(*w[root.idx_q + 2:root.idx_q + 4]) for s in result.segments for w in s.waypoints])
    np.testing.assert_allclose(unit, 1.0, atol=1e-9)  # (cos, sin) of the yaw, as pinocchio's SE(2)


@pytest.mark.parametrize("planner", ["sequence", "rrt"])
def test_pr2_carries_the_panel_with_both_grippers_around_the_pillar(planner: str) -> None:
    """A closed chain (arm, panel, arm) on a driving base: both grasps held at every
    sample (``dense_problems``), the base driving 2 m, off the straight line that runs
    the panel into the pillar."""
    scene, result = _valid_plan("pr2_two_hand", planner, timeout=60)
    graph = compile_graph(scene)
    assert {len(graph.state(s.from_state).grasps) for s in result.segments} == {2}
    root = scene.roots["pr2"]
    xy = np.array([w[root.idx_q:root.idx_q + 2] for s in result.segments for w in s.waypoints])
    assert np.ptp(xy[:, 1]) > 1.9
    pillar = scene.problem.environment["pillar"].pose.xyz
    panel = scene.objects["panel"]
    passing = [w for s in result.segments for w in s.waypoints if abs(w[panel.idx_q + 1] - pillar[1]) < 0.05]
    assert passing and all(abs(w[panel.idx_q] - pillar[0]) > 0.12 + 0.03 for w in passing)


def test_pr2_base_keeps_its_velocity_limits() -> None:
    scene, result = _valid_plan("pr2_boxes", "sequence", timeout=60)
    root = scene.roots["pr2"]
    v_max = scene.problem.robots["pr2"].root_velocity.linear * scene.problem.planner.max_velocity_scale
    for s in result.segments:
        for (a, ta), (b, tb) in zip(zip(s.waypoints[:-1], s.times[:-1]), zip(s.waypoints[1:], s.times[1:])):
            if tb > ta:
                v = pin.difference(scene.model, a, b)[root.idx_v:root.idx_v + 2] / (tb - ta)
                assert np.max(np.abs(v)) <= v_max * 1.01


def _balance_errors(scene, robot: str, q: np.ndarray, feet0: dict, com0: np.ndarray) -> float:
    model, data = scene.model, scene.model.createData()
    info = scene.balance[robot]
    pin.framesForwardKinematics(model, data, q)
    err = max(float(np.max(np.abs(pin.log6(feet0[f].inverse() * data.oMf[f]).vector))) for f in info.foot_frames)
    pin.centerOfMass(model, data, q, True)
    com = data.oMi[info.root_joint].act(data.com[info.root_joint])
    return max(err, float(np.max(np.abs(data.oMf[info.foot_frames[0]].actInv(com) - com0))))


def _worst_balance_error(scene, robot: str, result) -> float:
    """Largest error of the feet's poses and of the CoM in the first foot's frame, against
    the init's, over every waypoint and chord midpoint of the plan."""
    model, data = scene.model, scene.model.createData()
    info = scene.balance[robot]
    pin.framesForwardKinematics(model, data, scene.q_init)
    feet0 = {f: data.oMf[f].copy() for f in info.foot_frames}
    pin.centerOfMass(model, data, scene.q_init, True)
    com0 = data.oMf[info.foot_frames[0]].actInv(data.oMi[info.root_joint].act(data.com[info.root_joint]))
    worst = 0.0
    for s in result.segments:
        for a, b in zip(s.waypoints[:-1], s.waypoints[1:]):
            for u in (0.0, 0.5, 1.0):
                worst = max(worst, _balance_errors(scene, robot, pin.interpolate(model, a, b, u), feet0, com0))
    return worst


@pytest.mark.slow
def test_talos_keeps_its_balance_along_the_plan() -> None:
    scene, result = _valid_plan("talos_box", "sequence", timeout=120)
    assert _worst_balance_error(scene, "talos", result) < BALANCE_TOLERANCE
    box = scene.objects["box"]
    final = result.segments[-1].waypoints[-1]
    np.testing.assert_allclose(final[box.idx_q:box.idx_q + 3], scene.q_goal[box.idx_q:box.idx_q + 3], atol=1e-3)


def test_the_first_sequence_of_romeo_lets_go_of_the_turned_grasp_and_takes_it_again() -> None:
    """The goal's grasp holds the placard turned by pi about its pole: the shortest
    sequence (two steps) cannot change that, the first one searched passes it from hand to
    hand and back; a problem whose goal grasps nothing turned keeps its short sequences."""
    pp = PlanningProblem.of(scene_of("romeo_placard"), seed=0, timeout=30)
    first = next(state_sequences(pp, 6))
    assert [(s.transition.direction, tuple(s.transition.grasp)) for s in first] == [
        ("grasp", ("romeo/r_hand", "placard/high")), ("release", ("romeo/l_hand", "placard/low")),
        ("grasp", ("romeo/l_hand", "placard/low")), ("release", ("romeo/r_hand", "placard/high"))]
    assert first[2].final_grasp
    boxes = PlanningProblem.of(scene_of("pr2_boxes"), seed=0, timeout=30)
    assert len(next(state_sequences(boxes, 6))) == 2


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["sequence", "rrt"])
def test_romeo_turns_the_placard_hand_over_hand_standing(planner: str) -> None:
    """The placard is turned by pi about its pole, which no motion of a grasp's leaf
    does: each hand lets go and grasps it again, the other holding it meanwhile (never
    neither: the placard has no support), the feet and CoM kept along the way."""
    scene, result = _valid_plan("romeo_placard", planner, timeout=150)
    assert _worst_balance_error(scene, "romeo", result) < BALANCE_TOLERANCE
    graph = compile_graph(scene)
    held = [graph.state(s.from_state).grasps for s in result.segments] + [graph.state(result.segments[-1].to_state).grasps]
    assert all(held)
    released = {g for s in result.segments for g in set(graph.state(s.from_state).grasps) - set(graph.state(s.to_state).grasps)}
    assert ("romeo/l_hand", "placard/low") in released  # the goal's grasp was let go and taken again
    placard = scene.objects["placard"]
    final = result.segments[-1].waypoints[-1]
    turn = pin.XYZQUATToSE3(scene.q_init[placard.idx_q:placard.idx_q + 7]).rotation.T @ pin.XYZQUATToSE3(final[placard.idx_q:placard.idx_q + 7]).rotation
    assert abs(np.linalg.norm(pin.log3(turn)) - np.pi) < 1e-2
