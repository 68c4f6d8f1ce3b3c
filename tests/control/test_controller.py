"""Closed-loop behaviour: limits never crossed, continuous commands across stack switches
and measurement changes, grasp tracking of a measured object, completion."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.control import Controller, JointTrajectory, PseudoInverseSolver, QPCascade, stack_for_segment
from manipulation.control.state import robot_velocity_count

from .conftest import grasp_trajectory, run_closed_loop

DT = 0.002


def out_of_limits_target(scene) -> np.ndarray:
    """A configuration beyond the upper limit of every bounded robot joint."""
    q = scene.q_init.copy()
    nq = scene.robot_slice().stop
    hi = scene.model.upperPositionLimit[:nq]
    q[:nq] = hi + 0.5
    return q


@pytest.mark.parametrize("problem", ["ur3", "panda"])
@pytest.mark.parametrize("solver", [QPCascade, PseudoInverseSolver])
def test_joint_limits_are_never_crossed(problem, solver, request):
    scene = request.getfixturevalue(problem)
    target = out_of_limits_target(scene)
    traj = JointTrajectory.from_waypoints(scene.model, [0.0, 0.5], [scene.q_init, target])
    ctrl = Controller.for_scene(scene, solver())
    ctrl.set_stack(stack_for_segment(scene, "transit", traj), 0.0)
    nq = scene.robot_slice().stop
    lo, hi = scene.model.lowerPositionLimit[:nq], scene.model.upperPositionLimit[:nq]
    vmax = ctrl.stack.limits.velocity
    closest = np.inf
    for _, q, out in run_closed_loop(ctrl, scene.q_init, 0.0, 2.0, DT):
        assert np.all(q[:nq] >= lo) and np.all(q[:nq] <= hi)
        assert np.all(np.abs(out.qdot) <= vmax + 1e-12)
        closest = min(closest, float(np.min(hi - q[:nq])))
    assert closest < 1e-3  # the target pulled the joints to their limits


def switching_run(scene, switch_time: float):
    """A transit segment that ends while moving, then a grasp segment from where the first
    one ended, starting at rest: the commands at the boundary differ by the velocity."""
    first = grasp_trajectory(scene, "panda/hand", "box/top")
    moving = JointTrajectory.from_waypoints(scene.model, first.times, first.configs, np.tile(first.velocities[5], (len(first.times), 1)))
    ctrl = Controller.for_scene(scene, switch_time=switch_time)
    ctrl.set_stack(stack_for_segment(scene, "transit", moving), 0.0)
    commands, q = [], scene.q_init.copy()
    for t, q, out in run_closed_loop(ctrl, q, 0.0, 0.6, DT):
        commands.append(out.qdot)
    second = grasp_trajectory(scene, "panda/hand", "box/top", lift=0.1, start=moving.sample(0.6)[0], t0=0.6)
    ctrl.set_stack(stack_for_segment(scene, "grasp", second, gripper="panda/hand", handle="box/top"), 0.6)
    for _, q, out in run_closed_loop(ctrl, q, 0.6, 0.8, DT):
        commands.append(out.qdot)
    return np.array(commands)


def test_velocity_is_continuous_at_segment_boundaries(panda):
    jumps = np.abs(np.diff(switching_run(panda, switch_time=0.05), axis=0)).max(axis=1)
    unblended = np.abs(np.diff(switching_run(panda, switch_time=0.0), axis=0)).max(axis=1)
    boundary = 299  # between the last command of the first stack and the first of the second
    assert unblended[boundary] > 0.3  # without blending the command would jump
    assert jumps[boundary] < 0.01
    assert jumps.max() < unblended[boundary] / 5  # the blend fades out smoothly, no jump later


def grasp_controller(scene, measurement_blend_time: float = 0.1):
    traj = grasp_trajectory(scene, "panda/hand", "box/top")
    ctrl = Controller.for_scene(scene, measurement_blend_time=measurement_blend_time)
    ctrl.set_stack(stack_for_segment(scene, "grasp", traj, gripper="panda/hand", handle="box/top"), 0.0)
    return ctrl, traj


def displaced_box(scene, dx=(0.01, -0.008, 0.0), yaw=0.05) -> pin.SE3:
    M = scene.object_pose(scene.q_init, "box")
    return pin.SE3(M.rotation @ pin.rpy.rpyToMatrix(0, 0, yaw), M.translation + np.asarray(dx))


def test_grasp_task_follows_the_measured_object(panda):
    ctrl, traj = grasp_controller(panda)
    seen = {"box": displaced_box(panda)}
    last = None
    for t, q, out in run_closed_loop(ctrl, panda.q_init, 0.0, traj.end + 0.6, DT, measured=seen):
        last = out
    data = panda.model.createData()
    pin.framesForwardKinematics(panda.model, data, q)
    g = data.oMf[panda.grippers["panda/hand"].frame_id].copy()
    # the reference ends 5 cm before the handle along its -x: compare to the measured handle
    h_placement = panda.handles["box/top"].placement
    planned_end = traj.configs[-1]
    pin.framesForwardKinematics(panda.model, data, planned_end)
    planned_rel = data.oMf[panda.handles["box/top"].frame_id].actInv(data.oMf[panda.grippers["panda/hand"].frame_id])
    expected = seen["box"] * h_placement * planned_rel
    assert np.linalg.norm(pin.log6(expected.actInv(g)).vector) < 2e-3
    assert last.complete and last.converged[ctrl.stack.levels[0].tasks[0].name]


def test_measurement_switch_does_not_jump(panda):
    def commands(blend):
        ctrl, _ = grasp_controller(panda, blend)
        out = []
        q = panda.q_init.copy()
        for t, q, o in run_closed_loop(ctrl, q, 0.0, 0.3, DT):
            out.append(o.qdot)
        for t, q, o in run_closed_loop(ctrl, q, 0.3, 0.6, DT, measured={"box": displaced_box(panda, (0.03, 0.02, 0.0), 0.2)}):
            out.append(o.qdot)
        return np.abs(np.diff(np.array(out)[1:], axis=0)).max()
    unblended, blended = commands(0.0), commands(0.1)
    print(unblended, blended)
    assert unblended > 0.2
    assert blended < unblended / 5


def test_completion_waits_for_the_planned_end(panda):
    ctrl, traj = grasp_controller(panda)
    completed_at = None
    for t, q, out in run_closed_loop(ctrl, panda.q_init, 0.0, traj.end + 0.4, DT):
        if out.complete and completed_at is None:
            completed_at = t
        if t < traj.end:
            assert not out.complete
    # the coarse test trajectory (11 waypoints) lags a little; a plan's is denser
    assert completed_at is not None and completed_at <= traj.end + 0.3


def test_robot_only_state_takes_objects_from_the_plan(panda):
    ctrl, _ = grasp_controller(panda)
    full = ctrl.step(panda.q_init, 0.1).qdot
    ctrl2, _ = grasp_controller(panda)
    robot_only = ctrl2.step(panda.q_init[: robot_velocity_count(panda)], 0.1).qdot
    np.testing.assert_allclose(full, robot_only, atol=1e-9)
    with pytest.raises(ValueError, match="robot joints"):
        ctrl2.step(panda.q_init[:3], 0.1)
    with pytest.raises(ValueError, match="unknown objects"):
        ctrl2.step(panda.q_init, 0.1, {"ball": pin.SE3.Identity()})


def test_both_solvers_track_a_compatible_stack_alike(panda):
    traj = grasp_trajectory(panda, "panda/hand", "box/top")
    outs = []
    for solver in (QPCascade(), PseudoInverseSolver(damping=1e-6)):
        ctrl = Controller.for_scene(panda, solver)
        ctrl.set_stack(stack_for_segment(panda, "grasp", traj, gripper="panda/hand", handle="box/top"), 0.0)
        outs.append(np.array([o.qdot for _, _, o in run_closed_loop(ctrl, panda.q_init, 0.0, 0.5, DT)]))
    assert np.abs(outs[0]).max() > 0.1
    np.testing.assert_allclose(outs[0], outs[1], atol=1e-3)


def test_handover_brings_the_second_gripper_to_the_handle_the_first_one_holds(dual):
    """Both arms move; the bar goes with the left gripper (as a grasp holds it), and the
    right gripper reaches the bar's right handle held by the left one."""
    from manipulation.control import ConstantGain, ConstantPose, Level, PostureTask, RelativePoseTask, TaskFrame, TaskStack
    from manipulation.control.tasks import JointLimits

    model, data = dual.model, dual.model.createData()
    left, right = dual.grippers["left/gripper"], dual.grippers["right/gripper"]
    handle, held = dual.handles["bar/right_end"], dual.handles["bar/left_end"]
    bar = dual.objects["bar"]

    def attach(q):  # the bar where the left gripper holds it
        pin.framesForwardKinematics(model, data, q)
        q[bar.idx_q:bar.idx_q + 7] = pin.SE3ToXYZQUAT(data.oMf[left.frame_id] * held.placement.inverse())
        return q

    q = attach(dual.q_init.copy())
    target = pin.SE3(np.eye(3), np.array([-0.05, 0.0, 0.0]))  # 5 cm before the handle along its -x
    task = RelativePoseTask("handover", TaskFrame(right.name, right.frame_id),
                            TaskFrame(handle.name, handle.frame_id, left.frame_id, left.name),
                            ConstantPose(target.inverse()), ConstantGain(5.0))
    nv = robot_velocity_count(dual)
    stack = TaskStack("handover", "handover", JointLimits.from_model(model, nv, DT),
                      (Level("transition", (task,)),
                       Level("posture", (PostureTask("posture", JointTrajectory.constant(model, q), ConstantGain(1.0), tolerance=None),))),
                      0.0, 0.0)
    ctrl = Controller(model, nv, solver=QPCascade())
    ctrl.set_stack(stack, 0.0)
    moved = np.zeros(nv)
    for k in range(1500):
        out = ctrl.step(q, k * DT)
        dv = np.zeros(model.nv)
        dv[:nv] = out.qdot * DT
        q = attach(pin.integrate(model, q, dv))
        moved += np.abs(out.qdot) * DT
    assert moved[:6].sum() > 0.05 and moved[6:].sum() > 0.05  # both arms took part
    pin.framesForwardKinematics(model, data, q)
    reached = data.oMf[handle.frame_id].actInv(data.oMf[right.frame_id])
    assert np.linalg.norm(pin.log6(target.actInv(reached)).vector) < 1e-3
    assert out.converged["handover"]
