"""Stacks per segment kind, their order, their JSON, and errors a plan can cause."""

from __future__ import annotations

import json

import numpy as np
import pytest

from manipulation.control import CenterOfMassTask, JointTrajectory, PostureTask, RelativePoseTask, stack_for_segment, stacks_to_json
from manipulation.control.tasks import system_tasks
from manipulation.errors import ProblemError

from .conftest import grasp_trajectory


def segment(scene):
    return grasp_trajectory(scene, "panda/hand", "box/top") if "panda/hand" in scene.grippers else \
        JointTrajectory.constant(scene.model, scene.q_init, 0.0, 1.0)


@pytest.mark.parametrize("kind", ["transit", "transfer"])
def test_transit_and_transfer_are_limits_then_posture(panda, kind):
    stack = stack_for_segment(panda, kind, segment(panda))
    assert [lv.name for lv in stack.levels] == ["posture"]
    assert isinstance(stack.levels[0].tasks[0], PostureTask)
    assert stack.levels[0].tasks[0].tolerance is not None  # posture decides completion here


@pytest.mark.parametrize("kind,frames", [
    ("grasp", {"gripper": "panda/hand", "handle": "box/top"}),
    ("approach", {"gripper": "panda/hand", "handle": "box/top"}),
    ("release", {"gripper": "panda/hand", "handle": "box/top"}),
    ("put", {"gripper": "panda/hand", "surface": "box/bottom", "support": "table/top"}),
    ("lift", {"gripper": "panda/hand", "surface": "box/bottom", "support": "table/top"}),
])
def test_transition_stacks_put_the_transition_task_above_the_posture(panda, kind, frames):
    stack = stack_for_segment(panda, kind, segment(panda), **frames)
    assert [lv.name for lv in stack.levels] == ["transition", "posture"]
    task = stack.levels[0].tasks[0]
    assert isinstance(task, RelativePoseTask)
    if kind in ("put", "lift"):
        assert task.frame_a.name == "table/top" and task.frame_b.carrier_name == "panda/hand"
    else:
        assert (task.frame_a.name, task.frame_b.name) == ("panda/hand", "box/top")
    assert stack.levels[1].tasks[0].tolerance is None


def test_handover_relates_the_two_grippers(dual):
    traj = JointTrajectory.constant(dual.model, dual.q_init, 0.0, 1.0)
    stack = stack_for_segment(dual, "handover", traj, gripper="left/gripper", holder="right/gripper")
    task = stack.levels[0].tasks[0]
    assert (task.frame_a.name, task.frame_b.name) == ("left/gripper", "right/gripper")
    assert len(stack.limits.velocity) == 12  # both arms
    # with the handle: the handle held by the other gripper
    task = stack_for_segment(dual, "handover", traj, gripper="right/gripper", handle="bar/right_end",
                             holder="left/gripper").levels[0].tasks[0]
    assert (task.frame_a.name, task.frame_b.name, task.frame_b.carrier_name) == ("right/gripper", "bar/right_end", "left/gripper")


def test_symmetric_handle_masks_its_free_rotation():
    from .conftest import scene_of
    spheres = scene_of("ur3_spheres")
    handle = next(iter(spheres.handles.values()))
    stack = stack_for_segment(spheres, "grasp", JointTrajectory.constant(spheres.model, spheres.q_init, 0, 1),
                              gripper="ur3/gripper", handle=handle.name)
    assert stack.levels[0].tasks[0].mask == handle.mask and not all(handle.mask)
    assert [lv.name for lv in stack.levels] == ["transition", "posture"]  # the object lies: its turn stays free


def test_a_handle_held_by_the_other_hand_follows_the_planned_turn_one_level_below():
    """A handover of a symmetric handle: the rows its mask leaves out follow the plan in
    the level under the transition task (nothing else fixes the object's turn in the air)
    and never hold up completion."""
    from .conftest import scene_of
    romeo = scene_of("romeo_placard")
    handle = romeo.handles["placard/low"]
    stack = stack_for_segment(romeo, "handover", JointTrajectory.constant(romeo.model, romeo.q_init, 0, 1),
                              gripper="romeo/l_hand", handle=handle.name, holder="romeo/r_hand")
    names = [lv.name for lv in stack.levels]
    assert names == ["feet", "com", "transition", "transition_free", "posture"]
    task, free = stack.levels[2].tasks[0], stack.levels[3].tasks[0]
    assert free.mask == tuple(not m for m in handle.mask) and sum(free.mask) == 1
    assert (free.frame_a, free.frame_b, free.reference) == (task.frame_a, task.frame_b, task.reference)
    assert free.is_converged(np.full(1, 1.0))


def test_planned_reference_agrees_with_the_plan(panda):
    """Along the plan, the transition task has no error: it only acts where the world
    (a measured pose) differs from the plan."""
    from .conftest import state_at
    traj = segment(panda)
    task = stack_for_segment(panda, "grasp", traj, gripper="panda/hand", handle="box/top").levels[0].tasks[0]
    for t in (0.0, 0.7, 1.9, traj.end):
        np.testing.assert_allclose(task.compute_error(state_at(panda, traj.sample(t)[0], t)), 0.0, atol=1e-9)


def test_stacks_serialise_to_json(panda):
    stacks = [stack_for_segment(panda, "transit", segment(panda), name="0:transit"),
              stack_for_segment(panda, "grasp", segment(panda), gripper="panda/hand", handle="box/top", name="1:grasp")]
    doc = json.loads(stacks_to_json(stacks, problem_sha256="abc"))
    assert doc["format"] == "manip.stacks/1" and doc["problem_sha256"] == "abc"
    grasp = doc["stacks"][1]
    assert [lv["name"] for lv in grasp["levels"]] == ["hard_limits", "transition", "posture"]
    task = grasp["levels"][1]["tasks"][0]
    assert task["type"] == "relative_pose" and task["frame_a"] == {"name": "panda/hand"}
    assert task["gain"]["type"] == "adaptive"  # the problem's default
    assert task["tolerance"] == {"position": 0.003, "orientation": 0.03}
    assert grasp["levels"][2]["tasks"][0]["reference"]["waypoints"] == 11
    assert grasp["levels"][0]["tasks"][0]["period"] == pytest.approx(1 / 500)


def test_unknown_frames_are_named(panda):
    with pytest.raises(ProblemError, match="gripper 'panda/claw'.*Did you mean 'panda/hand'"):
        stack_for_segment(panda, "grasp", segment(panda), gripper="panda/claw", handle="box/top")
    with pytest.raises(ProblemError, match="needs a handle"):
        stack_for_segment(panda, "grasp", segment(panda), gripper="panda/hand")
    with pytest.raises(ValueError, match="unknown segment kind 'jump'"):
        stack_for_segment(panda, "jump", segment(panda))


def test_trajectory_arrays_are_accepted(panda):
    traj = segment(panda)
    stack = stack_for_segment(panda, "transit", (traj.times, traj.configs))
    assert stack.start == 0.0 and stack.end == traj.end


def test_fixed_base_robots_need_no_system_task(panda, dual):
    assert system_tasks(panda.model, 7) == ()
    assert system_tasks(dual.model, 12) == ()


def test_a_floating_base_gets_a_balance_task():
    import pinocchio as pin
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    model.appendBodyToJoint(j, pin.Inertia.FromBox(1.0, 0.1, 0.1, 0.1), pin.SE3.Identity())
    tasks = system_tasks(model, model.nv)
    assert len(tasks) == 1 and isinstance(tasks[0], CenterOfMassTask)


def test_a_mobile_base_follows_its_planned_pose_under_the_transition():
    import pinocchio as pin

    from manipulation.control import PlanarBaseTask

    from .conftest import scene_of, state_at

    pr2 = scene_of("pr2_boxes")
    q0 = pr2.q_init.copy()
    q1 = q0.copy()
    q1[:4] = [0.4, 0.3, np.cos(0.5), np.sin(0.5)]
    traj = JointTrajectory.from_waypoints(pr2.model, np.array([0.0, 2.0]), np.array([q0, q1]))
    stack = stack_for_segment(pr2, "transit", traj)
    assert [lv.name for lv in stack.levels] == ["base", "posture"]
    grasp = stack_for_segment(pr2, "grasp", traj, gripper="pr2/r_gripper", handle="box/side")
    assert [lv.name for lv in grasp.levels] == ["transition", "base", "posture"]  # the grasp may take the base along
    base = stack.levels[0].tasks[0]
    assert isinstance(base, PlanarBaseTask) and base.name == "base:pr2/root_joint"
    assert list(stack.limits.velocity[:3]) == [0.5, 0.5, 0.8]  # root_velocity bounds the base's twist
    # the error is the base's SE(2) pose in its planned one; the Jacobian its derivative
    rng = np.random.default_rng(3)
    q = pin.integrate(pr2.model, traj.sample(1.0)[0], np.concatenate([[0.02, -0.01, 0.05], np.zeros(pr2.model.nv - 3)]))
    J, v, e = base.linear_equation(state_at(pr2, q, 1.0))
    assert np.allclose(e, [0.02, -0.01, 0.05], atol=1e-9)
    assert np.allclose(J[:, 3:], 0.0)
    dq = np.zeros(pr2.model.nv)
    dq[: J.shape[1]] = rng.normal(size=J.shape[1])
    h = 1e-6
    ep = base.linear_equation(state_at(pr2, pin.integrate(pr2.model, q, h * dq), 1.0))[2]
    em = base.linear_equation(state_at(pr2, pin.integrate(pr2.model, q, -h * dq), 1.0))[2]
    assert np.allclose((ep - em) / (2 * h), J @ dq[: J.shape[1]], atol=1e-6)


def test_a_camera_on_a_free_head_keeps_the_object_in_view():
    """PR2's head camera: a gaze level (pan and tilt) on the box's marker under the
    transition in every segment that has an object, none in a transit, none for a robot
    whose camera is fixed or absent (pr2_boxes)."""
    from manipulation.control.tasks.gaze import GazeTask
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    from .conftest import PROBLEMS, scene_of

    pr2 = build_scene(load_problem(PROBLEMS.parent / "benchmarks" / "problems" / "pr2_boxes_camera.yaml"))
    traj = JointTrajectory.constant(pr2.model, pr2.q_init, 0.0, 1.0)
    for kind in ("grasp", "release", "transfer"):
        stack = stack_for_segment(pr2, kind, traj, gripper="pr2/r_gripper", handle="box/side")
        names = [lv.name for lv in stack.levels]
        # under the transition task (a transfer not ending on a placement has none), over the base and posture
        assert names == (["gaze"] if kind == "transfer" else ["transition", "gaze"]) + ["base", "posture"]
        (gaze,) = stack.levels[names.index("gaze")].tasks
        assert isinstance(gaze, GazeTask) and gaze.name == "gaze:head->box/top"
        described = json.loads(stacks_to_json([stack]))["stacks"][0]["levels"]
        (task,) = next(lv for lv in described if lv["name"] == "gaze")["tasks"]
        assert task["type"] == "gaze" and task["camera"] == "head" and task["velocity_columns"] == [3, 4]
        # the head the gaze turns off its plan does not hold a transfer back
        assert stack.levels[-1].tasks[0].exclude == (3, 4)
    assert "gaze" not in [lv.name for lv in stack_for_segment(pr2, "transit", traj).levels]
    for name, gripper, handle in (("pr2_boxes", "pr2/r_gripper", "box/side"), ("talos_box", "talos/right_gripper", "box/top")):
        # no camera; a head locked, whose camera only the torso moves, which carries the hand too
        other = scene_of(name)
        still = stack_for_segment(other, "grasp", JointTrajectory.constant(other.model, other.q_init, 0.0, 1.0),
                                  gripper=gripper, handle=handle)
        assert "gaze" not in [lv.name for lv in still.levels]


def test_a_standing_robot_holds_its_feet_where_the_segment_starts():
    """The feet's references are the soles where they stand at ``stance`` (in the
    simulator they settle into the floor's contact below the plan's init), the plan's
    init without it."""
    import pinocchio as pin

    from manipulation.control.tasks.balance import FootContactTask

    from .conftest import scene_of

    talos = scene_of("talos_box")
    traj = JointTrajectory.constant(talos.model, talos.q_init, 0.0, 1.0)
    sunk = talos.q_init.copy()
    sunk[2] -= 0.002  # the whole robot 2 mm lower
    data = talos.model.createData()
    for stance, q in ((None, talos.q_init), (sunk, sunk)):
        stack = stack_for_segment(talos, "transit", traj, stance=stance)
        feet = stack.levels[0].tasks
        assert stack.levels[0].name == "feet" and all(isinstance(f, FootContactTask) for f in feet)
        pin.framesForwardKinematics(talos.model, data, q)
        for f in feet:
            assert np.allclose(f.target.translation, data.oMf[f.frame_id].translation, atol=1e-12)


def test_a_transfer_to_the_goal_servos_the_held_object_in_the_world():
    """``to_goal``: the transfer's transition task is the object's pose in the world,
    its frame carried by the gripper that holds it, along the plan."""
    from .conftest import scene_of, state_at

    romeo = scene_of("romeo_placard")
    traj = JointTrajectory.constant(romeo.model, romeo.q_init, 0.0, 1.0)
    assert "transition" not in [lv.name for lv in stack_for_segment(romeo, "transfer", traj).levels]
    stack = stack_for_segment(romeo, "transfer", traj, gripper="romeo/l_hand", handle="placard/low", to_goal=True)
    names = [lv.name for lv in stack.levels]
    assert names == ["feet", "com", "transition", "posture"]
    task = stack.levels[2].tasks[0]
    assert isinstance(task, RelativePoseTask) and task.frame_a.frame_id == 0
    assert task.frame_b.frame_id == romeo.objects["placard"].frame_id and task.frame_b.carrier_name == "romeo/l_hand"
    assert np.allclose(task.compute_error(state_at(romeo, romeo.q_init, 0.5)), 0.0, atol=1e-9)  # as planned
    assert stack.levels[-1].tasks[0].tolerance is None  # the object's pose decides completion
