"""Planned joint trajectories and pose references."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from manipulation.control import JointTrajectory, PoseInterpolation


def test_waypoints_are_reached_and_velocities_are_continuous(panda):
    q0, q1 = panda.q_init.copy(), panda.q_init.copy()
    q1[:7] += 0.3
    configs = [pin.interpolate(panda.model, q0, q1, s) for s in (0.0, 0.2, 0.7, 1.0)]
    traj = JointTrajectory.from_waypoints(panda.model, [0.0, 0.5, 1.0, 2.0], configs)
    for t, q in zip(traj.times, configs):
        np.testing.assert_allclose(traj.sample(t)[0], q, atol=1e-12)
    np.testing.assert_allclose(traj.sample(0.0)[1], 0.0)
    np.testing.assert_allclose(traj.sample(2.0)[1], 0.0)
    np.testing.assert_allclose(traj.sample(5.0)[0], q1)
    v = np.array([traj.sample(t)[1] for t in np.linspace(0, 2, 401)])
    assert np.abs(np.diff(v, axis=0)).max() < 0.01
    # an inner waypoint's velocity: mean of its segments
    np.testing.assert_allclose(traj.sample(0.5)[1][:7], 0.5 * (0.06 / 0.5 + 0.15 / 0.5) * np.ones(7), atol=1e-9)


def test_bad_arrays_are_refused(panda):
    with pytest.raises(ValueError, match="configs"):
        JointTrajectory.from_waypoints(panda.model, [0.0, 1.0], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="decrease"):
        JointTrajectory.from_waypoints(panda.model, [0.0, 1.0, 0.5], [panda.q_init] * 3)


def test_repeated_times_collapse_onto_the_last_waypoint(panda):
    q1 = panda.q_init.copy()
    q1[:7] += 0.2
    traj = JointTrajectory.from_waypoints(panda.model, [0.0, 0.0], [panda.q_init, q1])
    assert len(traj.times) == 1 and traj.start == traj.end == 0.0
    np.testing.assert_allclose(traj.sample(0.0)[0], q1)
    np.testing.assert_allclose(traj.sample(0.0)[1], 0.0)


def test_pose_interpolation_twist_is_the_derivative():
    a = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.2, 0.3), np.array([0.1, 0.0, 0.2]))
    b = pin.SE3(pin.rpy.rpyToMatrix(-0.3, 0.4, 0.1), np.array([0.3, -0.1, 0.1]))
    ref = PoseInterpolation(a, b, 1.0, 2.0)
    assert ref(0.0)[0].isApprox(a) and ref(3.0)[0].isApprox(b)
    h = 1e-6
    M, V = ref(1.3)
    numeric = pin.log6(M.actInv(ref(1.3 + h)[0])).vector / h
    np.testing.assert_allclose(V, numeric, atol=1e-5)
