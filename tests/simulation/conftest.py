"""The bundled problems compiled once per session: scene and MuJoCo model."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from manipulation.scene import Scene, build_scene
from manipulation.simulation import MujocoScene, build_mujoco_model
from manipulation.spec import load_problem

PROBLEMS = Path(__file__).resolve().parents[2] / "problems"
# a free-flyer that does not stand (no balance) is not simulated (build_mujoco_model refuses it)
BUNDLED = sorted(p.stem for p in PROBLEMS.glob("*.yaml")
                 if all(r.root_joint != "freeflyer" or r.balance is not None for r in load_problem(p).problem.robots.values()))


@functools.cache
def compiled(name: str) -> tuple[Scene, MujocoScene]:
    scene = build_scene(load_problem(PROBLEMS / f"{name}.yaml"))
    return scene, build_mujoco_model(scene)


@pytest.fixture(params=BUNDLED)
def bundled(request) -> tuple[Scene, MujocoScene]:
    return compiled(request.param)


def grasp_configuration(scene, gripper: str, handle: str, q0: np.ndarray, offset: float = 0.0) -> np.ndarray:
    """Robot joints putting ``gripper`` on ``handle`` (backed off ``offset`` along the
    approach axis x), by damped Gauss-Newton on the SE(3) error."""
    model, data = scene.model, scene.model.createData()
    g, h = scene.grippers[gripper].frame_id, scene.handles[handle].frame_id
    robot = np.arange(scene.robot_slice().stop)
    q = q0.copy()
    for _ in range(200):
        pin.framesForwardKinematics(model, data, q)
        target = data.oMf[h] * pin.SE3(np.eye(3), np.array([-offset, 0.0, 0.0]))
        err = pin.log6(data.oMf[g].inverse() * target).vector
        if np.linalg.norm(err) < 1e-10:
            break
        J = pin.computeFrameJacobian(model, data, q, g, pin.LOCAL)[:, robot]
        dq = np.zeros(model.nv)
        step = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), err)
        dq[robot] = step * min(1.0, 0.2 / np.linalg.norm(step))
        q = np.clip(pin.integrate(model, q, dq), model.lowerPositionLimit, model.upperPositionLimit)
    assert np.linalg.norm(err) < 1e-8
    return q
