"""A gripper's reach: a bound on how far a fixed-base arm takes its gripper, which lets a
waypoint out of it be refused before its projection."""

import numpy as np
import pinocchio as pin

from manipulation.planning.problem import PlanningProblem, Reach

from .conftest import scene_of


def test_the_reach_bounds_every_configuration_of_the_arm() -> None:
    scene = scene_of("dual_arm_handover")
    pp = PlanningProblem.of(scene, seed=0, timeout=30)
    data = scene.model.createData()
    for _ in range(500):
        q = pp.random_robot(pp.q_start)
        pin.framesForwardKinematics(scene.model, data, q)
        for name, gripper in scene.grippers.items():
            reach = pp._reach[name]
            assert reach is not None and reach.reaches(data.oMf[gripper.frame_id], full=True)
            assert reach.reaches(data.oMf[gripper.frame_id], full=False)
    far = pin.SE3(np.eye(3), reach.anchor + np.array([reach.span + 0.2, 0.0, 0.0]))
    assert not reach.reaches(far * reach.wrist, full=True)


def test_a_mobile_base_has_no_reach() -> None:
    scene = scene_of("tiago_panel")
    assert scene.roots  # its base moves on the floor: no joint origin stays put
    for gripper in scene.grippers.values():
        if not gripper.on_object:
            assert Reach.of(scene.model, gripper.frame_id) is None


def test_a_handle_on_the_other_arms_table_is_out_of_reach_and_its_projection_fails() -> None:
    """dual_arm_handover: the bar starts on a table only the left arm reaches; the right
    arm's pregrasp is refused, and projecting it from many guesses never succeeds."""
    pp = PlanningProblem.of(scene_of("dual_arm_handover"), seed=0, timeout=30)
    right = next(t for t in pp.graph.transitions if t.name.startswith("right/gripper > bar/right_end | f_01"))
    left = next(t for t in pp.graph.transitions if t.name.startswith("left/gripper > bar/left_end | f_01"))
    assert pp.reachable(left.name, pp.q_start) and not pp.reachable(right.name, pp.q_start)
    cs = pp.constraints.target(right.name, pp.q_start)
    assert not any(cs.project(pp.random_robot(pp.q_start)).success for _ in range(20))


def test_a_release_onto_the_other_arms_table_is_out_of_reach() -> None:
    """The left arm cannot put the bar down where the goal has it (the right arm's table):
    the release's anchor is refused before its projection."""
    from manipulation.graph import Grasp

    pp = PlanningProblem.of(scene_of("dual_arm_handover"), seed=0, timeout=30)
    left = next(c for s in pp.graph.states for c in s.constraints
                if isinstance(c, Grasp) and c.gripper == "left/gripper" and c.handle == "bar/left_end")
    assert pp.grasp_reachable(left, pp.q_start) and not pp.grasp_reachable(left, pp.q_goal)
