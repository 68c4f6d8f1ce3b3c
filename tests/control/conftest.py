"""Scenes of the bundled problems and helpers shared by the control tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulation.control import Controller, JointTrajectory
from manipulation.control.state import ControlState
from manipulation.control.state import robot_velocity_count
from manipulation.scene import build_scene
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


def scene_of(name: str):
    return build_scene(load_problem(PROBLEMS / f"{name}.yaml"))


@pytest.fixture(scope="session")
def ur3():
    return scene_of("ur3_box_table")


@pytest.fixture(scope="session")
def panda():
    return scene_of("panda_box")


@pytest.fixture(scope="session")
def dual():
    return scene_of("dual_arm_handover")


def state_at(scene, q: np.ndarray, t: float = 0.0) -> ControlState:
    return ControlState.compute(scene.model, scene.model.createData(), q, t, robot_velocity_count(scene))


def robot_step(scene, q: np.ndarray, dq_robot: np.ndarray) -> np.ndarray:
    """``q`` moved by ``dq_robot`` on the robot joints, objects unchanged."""
    dv = np.zeros(scene.nv)
    dv[: len(dq_robot)] = dq_robot
    return pin.integrate(scene.model, q, dv)


def grasp_trajectory(scene, gripper: str, handle: str, duration: float = 3.0, lift: float = 0.0,
                     start: np.ndarray | None = None, t0: float = 0.0) -> JointTrajectory:
    """A planned segment from ``start`` (default ``q_init``) at ``t0`` to a configuration
    ``lift`` + 5 cm before the handle, solved with a few damped Gauss-Newton steps: enough
    for the controller, not a plan."""
    model, data = scene.model, scene.model.createData()
    g, h = scene.grippers[gripper].frame_id, scene.handles[handle].frame_id
    nv = robot_velocity_count(scene)
    q0 = scene.q_init if start is None else start
    q = q0.copy()
    offset = pin.SE3(np.eye(3), np.array([-0.05 - lift, 0.0, 0.0]))  # pregrasp-like, along -x of the handle
    for _ in range(60):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        E = (data.oMf[h] * offset).actInv(data.oMf[g])
        e = pin.log6(E).vector
        if np.linalg.norm(e) < 1e-6:
            break
        J = (pin.Jlog6(E) @ pin.getFrameJacobian(model, data, g, pin.LOCAL))[:, :nv]
        dq = -J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), e)
        q = robot_step(scene, q, 0.5 * dq)
        q[:nv] = np.clip(q[:nv], model.lowerPositionLimit[:nv] + 0.05, model.upperPositionLimit[:nv] - 0.05)
    times = t0 + np.linspace(0.0, duration, 11)
    configs = np.array([pin.interpolate(model, q0, q, s) for s in np.linspace(0.0, 1.0, 11)])
    return JointTrajectory.from_waypoints(model, times, configs)


def run_closed_loop(controller: Controller, q0: np.ndarray, t0: float, t1: float, dt: float, measured=None):
    """Integrate the command with explicit Euler on the robot joints; yields (t, q, output)."""
    scene_model = controller.model
    q, t = q0.copy(), t0
    while t < t1 - 1e-12:
        out = controller.step(q, t, measured)
        dv = np.zeros(scene_model.nv)
        dv[: controller.nv] = out.qdot
        q = pin.integrate(scene_model, q, dv * dt)
        t += dt
        yield t, q, out
