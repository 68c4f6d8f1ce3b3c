"""Every task Jacobian against finite differences through pin.integrate, and the
feed-forward against the time derivative of the error."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.control import (
    BasePoseTask,
    CenterOfMassTask,
    ConstantGain,
    JointTrajectory,
    PoseInterpolation,
    PostureTask,
    RelativePoseTask,
    TaskFrame,
)
from manipulation.control.state import robot_velocity_count

from .conftest import robot_step, state_at

H = 1e-6


def numeric_jacobian(scene, task, q, t=0.3, move=robot_step):
    nv = robot_velocity_count(scene)
    J = np.zeros((len(task.compute_error(state_at(scene, q, t))), nv))
    for k in range(nv):
        d = np.zeros(nv)
        d[k] = H
        J[:, k] = (task.compute_error(state_at(scene, move(scene, q, d), t))
                   - task.compute_error(state_at(scene, move(scene, q, -d), t))) / (2 * H)
    return J


def random_q(scene, seed):
    rng = np.random.default_rng(seed)
    q = scene.q_init.copy()
    nq = scene.robot_slice().stop
    lo, hi = scene.model.lowerPositionLimit[:nq], scene.model.upperPositionLimit[:nq]
    q[:nq] = rng.uniform(np.maximum(lo, -2.5), np.minimum(hi, 2.5))
    return q


def moving_reference(scene, q):
    data = scene.model.createData()
    pin.framesForwardKinematics(scene.model, data, q)
    M0 = pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5), np.array([0.1, -0.05, 0.2]))
    return PoseInterpolation(M0, M0 * pin.exp6(np.array([0.05, 0.1, -0.02, 0.4, -0.3, 0.2])), 0.0, 1.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_grasp_task_jacobian_matches_finite_differences(ur3, seed):
    g, h = ur3.grippers["ur3/gripper"], ur3.handles["box/handle"]
    q = random_q(ur3, seed)
    task = RelativePoseTask("grasp", TaskFrame(g.name, g.frame_id), TaskFrame(h.name, h.frame_id),
                            moving_reference(ur3, q), ConstantGain(1.0))
    J = task.compute_jacobian(state_at(ur3, q, 0.3))
    assert np.abs(J).max() > 0.1  # the gripper moves with the arm
    np.testing.assert_allclose(J, numeric_jacobian(ur3, task, q), atol=1e-6)


def test_masked_task_keeps_the_constrained_rows(ur3):
    g, h = ur3.grippers["ur3/gripper"], ur3.handles["box/handle"]
    q = random_q(ur3, 3)
    full = RelativePoseTask("g", TaskFrame(g.name, g.frame_id), TaskFrame(h.name, h.frame_id), moving_reference(ur3, q), ConstantGain(1.0))
    masked = RelativePoseTask("g", full.frame_a, full.frame_b, full.reference, full.gain, mask=(True,) * 3 + (False, True, True))
    s = state_at(ur3, q, 0.3)
    np.testing.assert_allclose(masked.compute_jacobian(s), full.compute_jacobian(s)[[0, 1, 2, 4, 5]])
    np.testing.assert_allclose(masked.compute_jacobian(s), numeric_jacobian(ur3, masked, q), atol=1e-6)


def carried_step(gripper_frame: int, obj: str):
    """Robot step that moves the object with the gripper, as a grasp holds it."""
    def move(scene, q, d):
        data = scene.model.createData()
        pin.framesForwardKinematics(scene.model, data, q)
        g_M_o = data.oMf[gripper_frame].actInv(scene.object_pose(q, obj))
        q2 = robot_step(scene, q, d)
        pin.framesForwardKinematics(scene.model, data, q2)
        i = scene.objects[obj].idx_q
        q2[i:i + 7] = pin.SE3ToXYZQUAT(data.oMf[gripper_frame] * g_M_o)
        return q2
    return move


def test_held_surface_jacobian_moves_with_the_gripper(panda):
    g, box, table = panda.grippers["panda/hand"], panda.surfaces["box/bottom"], panda.surfaces["table/top"]
    q = random_q(panda, 4)
    task = RelativePoseTask("put", TaskFrame(table.name, table.frame_id), TaskFrame(box.name, box.frame_id, g.frame_id, g.name),
                            moving_reference(panda, q), ConstantGain(1.0))
    J = task.compute_jacobian(state_at(panda, q, 0.3))
    np.testing.assert_allclose(J, numeric_jacobian(panda, task, q, move=carried_step(g.frame_id, "box")), atol=1e-6)
    # not held, the object's surface does not depend on the robot joints
    loose = RelativePoseTask("put", task.frame_a, TaskFrame(box.name, box.frame_id), task.reference, task.gain)
    np.testing.assert_allclose(loose.compute_jacobian(state_at(panda, q, 0.3)), 0.0, atol=1e-12)


def test_gripper_gripper_jacobian_matches_finite_differences(dual):
    a, b = dual.grippers["left/gripper"], dual.grippers["right/gripper"]
    q = random_q(dual, 5)
    task = RelativePoseTask("handover", TaskFrame(a.name, a.frame_id), TaskFrame(b.name, b.frame_id), moving_reference(dual, q), ConstantGain(1.0))
    J = task.compute_jacobian(state_at(dual, q, 0.3))
    assert np.abs(J[:, :6]).max() > 0.1 and np.abs(J[:, 6:]).max() > 0.1  # both arms count
    np.testing.assert_allclose(J, numeric_jacobian(dual, task, q), atol=1e-6)


def test_relative_pose_feedforward_is_minus_the_time_derivative_of_the_error(ur3):
    g, h = ur3.grippers["ur3/gripper"], ur3.handles["box/handle"]
    q = random_q(ur3, 6)
    task = RelativePoseTask("grasp", TaskFrame(g.name, g.frame_id), TaskFrame(h.name, h.frame_id), moving_reference(ur3, q), ConstantGain(1.0))
    t = 0.4
    de_dt = (task.compute_error(state_at(ur3, q, t + H)) - task.compute_error(state_at(ur3, q, t - H))) / (2 * H)
    ff = task.compute_feedforward(state_at(ur3, q, t))
    assert np.linalg.norm(ff) > 0.05
    np.testing.assert_allclose(ff, -de_dt, atol=1e-6)


def test_linear_equation_is_error_jacobian_and_feedforward(ur3):
    g, h = ur3.grippers["ur3/gripper"], ur3.handles["box/handle"]
    q = random_q(ur3, 7)
    task = RelativePoseTask("grasp", TaskFrame(g.name, g.frame_id), TaskFrame(h.name, h.frame_id), moving_reference(ur3, q), ConstantGain(2.0))
    s = state_at(ur3, q, 0.5)
    J, v, e = task.linear_equation(s)
    np.testing.assert_allclose(J, task.compute_jacobian(s))
    np.testing.assert_allclose(e, task.compute_error(s))
    np.testing.assert_allclose(v, task.compute_feedforward(s) - 2.0 * e)


def test_posture_jacobian_and_feedforward(panda):
    q0 = panda.q_init
    q1 = random_q(panda, 8)
    traj = JointTrajectory.from_waypoints(panda.model, [0.0, 0.5, 1.0], [q0, pin.interpolate(panda.model, q0, q1, 0.5), q1])
    task = PostureTask("posture", traj, ConstantGain(1.0))
    q = random_q(panda, 9)
    s = state_at(panda, q, 0.5)
    np.testing.assert_allclose(task.compute_jacobian(s), numeric_jacobian(panda, task, q, t=0.5), atol=1e-6)
    np.testing.assert_allclose(task.compute_error(s), (q - traj.sample(0.5)[0])[:7], atol=1e-12)
    np.testing.assert_allclose(task.compute_feedforward(s), traj.sample(0.5)[1][:7])


def test_center_of_mass_jacobian_matches_finite_differences(panda):
    task = CenterOfMassTask("balance", np.array([0.1, 0.0]))
    q = random_q(panda, 10)
    np.testing.assert_allclose(task.compute_jacobian(state_at(panda, q)), numeric_jacobian(panda, task, q, t=0.0), atol=1e-6)


def test_base_pose_jacobian_matches_finite_differences(ur3):
    frame = ur3.grippers["ur3/gripper"].frame_id  # any robot frame stands for a base here
    task = BasePoseTask("base", frame, pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.2, 0.1, 0.3])))
    q = random_q(ur3, 11)
    np.testing.assert_allclose(task.compute_jacobian(state_at(ur3, q)), numeric_jacobian(ur3, task, q, t=0.0), atol=1e-6)


def test_pose_task_convergence_needs_both_tolerances(ur3):
    g, h = ur3.grippers["ur3/gripper"], ur3.handles["box/handle"]
    task = RelativePoseTask("g", TaskFrame(g.name, g.frame_id), TaskFrame(h.name, h.frame_id), moving_reference(ur3, ur3.q_init),
                            ConstantGain(1.0), position_tolerance=0.003, orientation_tolerance=0.03)
    assert task.is_converged(np.array([0.002, 0, 0, 0.02, 0, 0]))
    assert not task.is_converged(np.array([0.004, 0, 0, 0, 0, 0]))
    assert not task.is_converged(np.array([0, 0, 0, 0, 0.031, 0]))


def test_joint_limits_slow_a_joint_so_that_it_can_stop_before_its_limit():
    """Near a limit the bound is also sqrt(2 a d) with a = BRAKING x the velocity limit: a
    joint commanded at full speed towards its limit brakes (the servos lag the command;
    pr2_boxes_camera's elbow went 1 cm past its limit without it)."""
    import pinocchio as pin

    from manipulation.control.state import ControlState
    from manipulation.control.tasks.limits import BRAKING, JointLimits

    model = pin.Model()
    model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    model.lowerPositionLimit[:], model.upperPositionLimit[:], model.velocityLimit[:] = -1.0, 1.0, 3.0
    limits = JointLimits.from_model(model, 1, 0.002)
    far = limits.bounds(ControlState.compute(model, model.createData(), np.array([0.0]), 0.0, 1))
    assert far[1][0] == pytest.approx(3.0)  # far from the limit: the velocity limit
    d = 0.01
    near = limits.bounds(ControlState.compute(model, model.createData(), np.array([1.0 - d]), 0.0, 1))
    assert near[1][0] == pytest.approx(np.sqrt(2 * BRAKING * 3.0 * d)) and near[1][0] < 0.5 * d / 0.002
    assert near[0][0] == pytest.approx(-3.0)  # away from it, free


@pytest.fixture(scope="module")
def pr2_camera():
    from manipulation.scene import build_scene
    from manipulation.spec import load_problem

    from .conftest import PROBLEMS

    return build_scene(load_problem(PROBLEMS.parent / "benchmarks" / "problems" / "pr2_boxes_camera.yaml"))


def _gaze(scene):
    from manipulation.control.tasks.gaze import GazeTask, gaze_columns

    cam, marker = scene.cameras["head"], scene.markers["box/top"]
    columns = gaze_columns(scene.model, cam.frame_id, (scene.grippers["pr2/r_gripper"].frame_id,), robot_velocity_count(scene))
    return GazeTask("gaze", cam.frame_id, marker.frame_id, columns, ConstantGain(1.0))


def test_gaze_moves_the_head_only_and_its_jacobian_matches_finite_differences(pr2_camera):
    task = _gaze(pr2_camera)
    names = pr2_camera.variable_names()
    assert [names[k + 1] for k in task.columns] == ["pr2/head_pan_joint", "pr2/head_tilt_joint"]  # planar root: 4 q, 3 v
    for seed in (0, 1, 2):
        q = pr2_camera.q_init.copy()
        rng = np.random.default_rng(seed)
        q[4:6] = rng.uniform([-1.0, -0.3], [1.0, 1.2])  # pan, tilt
        J = task.compute_jacobian(state_at(pr2_camera, q))
        numeric = numeric_jacobian(pr2_camera, task, q, t=0.0)
        cols = list(task.columns)
        assert np.abs(J[:, cols]).max() > 0.1
        np.testing.assert_allclose(J[:, cols], numeric[:, cols], atol=1e-6)
        others = np.setdiff1d(np.arange(J.shape[1]), cols)
        assert np.all(J[:, others] == 0.0) and np.abs(numeric[:, others]).max() > 0.1  # the base and torso move it too


def test_gaze_error_is_the_turn_from_the_optical_axis_to_the_target():
    from manipulation.control.tasks.gaze import gaze_error

    assert np.allclose(gaze_error(np.array([0.0, 0.0, 2.0]))[0], 0.0)
    e, _ = gaze_error(np.array([1.0, 0.0, 1.0]))
    np.testing.assert_allclose(e, [np.pi / 4, 0.0])
    e, _ = gaze_error(np.array([0.0, 1e-3, -1.0]))  # behind: the error is near pi, not near zero
    assert np.linalg.norm(e) > 3.1
    for r in (np.array([0.3, -0.2, 0.9]), np.array([1e-12, 0.0, 0.5]), np.array([0.2, 0.1, -0.4])):
        _, de = gaze_error(r)
        numeric = np.column_stack([(gaze_error(r + d)[0] - gaze_error(r - d)[0]) / (2 * H) for d in H * np.eye(3)])
        np.testing.assert_allclose(de, numeric, atol=1e-5)


def test_gaze_brings_the_target_onto_the_optical_axis(pr2_camera):
    task = _gaze(pr2_camera)
    q = pr2_camera.q_init.copy()
    q[4:6] = [0.6, 0.1]
    e0 = np.linalg.norm(task.compute_error(state_at(pr2_camera, q)))
    for _ in range(200):  # Gauss-Newton on the head, as the solver would at gain 1
        J, v, e = task.linear_equation(state_at(pr2_camera, q))
        q = robot_step(pr2_camera, q, np.linalg.pinv(J) @ v * 0.05)
    assert e0 > 0.3 and np.linalg.norm(task.compute_error(state_at(pr2_camera, q))) < 0.3 * e0 * np.exp(-10.0) + 1e-4
